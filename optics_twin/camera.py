"""The detector as a camera: the traced spot rendered on the pixel grid, and the spot fitted back from an image.

:class:`CameraModel` turns the rays that reached the sensor into the image a real camera would give:
the hits binned on the detector's pixel grid (``pixels`` in the beamline file, local x along image
columns, local y along rows, row 0 at -height/2), scaled to the photo-electrons of the exposure,
blurred by the point spread (a Gaussian, in pixels), on a background, with shot noise (Poisson), read
noise (Gaussian, electrons) and a 12-bit ADC that saturates. Every number is settable; the defaults
(:meth:`CameraModel.default`) are those of a typical CMOS beam camera, and :meth:`CameraModel.ideal`
turns every imperfection off.

:func:`fit_spot` measures the spot the way beam profilers do (ISO 11146): subtract the background
(the median of the image's border), find the spot from the pixels above a noise threshold (on a copy
smoothed over 2 pixels), then iterate second moments of the background-subtracted image (noise and
tails included, so neither biases the widths) inside a window of three beam widths around the
centroid until they settle. Far above the default camera noise (ten times, on system1) the window's noise
dominates the second moments and the fit fails (benchmarks/camera_noise.py, results/bluesky). It returns the
paper's state ``[cx, cy, a, b]`` (centroid and 2-sigma half-widths along the detector axes, mm) and
whether there was a beam at all (enough signal above the noise); too little light is "no beam",
never a made-up number, and a spot that reaches the sensor's edge is flagged as clipped.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.ndimage import gaussian_filter

DETECTION_BLUR_PX = 2.0  # Gaussian sigma (pixels) of the copy the spot is found on
FULL_SCALE = 4095  # 12-bit
IMAGE_RAYS = 2**16
"""Rays traced for a rendered frame (the file's ``rays``, often 1 024, draw a frame of blurred dots): at the
default camera each ray then carries ~30 photo-electrons and a spot of system1's size spreads ~30 rays over
each pixel before the point spread, so the frame's grain is the shot noise's, as a camera's is. 2^16 rays
trace in ~25 ms on the 2-core CPU (system1, system2, kb_synchrotron)."""


@dataclass(frozen=True)
class CameraModel:
    """How a camera turns light into counts. Units: exposure ms, signal electrons, blur pixels."""

    exposure_ms: float = 10.0
    electrons_per_ms: float = 2.0e5  # the whole beam's photo-electrons per ms of exposure
    blur_px: float = 1.5  # point spread, Gaussian sigma in pixels
    background: float = 100.0  # counts (ADC offset and dark signal)
    shot_noise: bool = True
    read_noise_e: float = 5.0  # electrons rms
    gain_e_per_count: float = 1.0
    saturation: int = FULL_SCALE

    @classmethod
    def default(cls) -> CameraModel:
        return cls()

    def full_signal(self) -> float:
        """Background-subtracted counts of the whole beam in one exposure."""
        return self.electrons_per_ms * self.exposure_ms / self.gain_e_per_count

    @classmethod
    def ideal(cls) -> CameraModel:
        """No blur, no background, no noise, no saturation: the binned rays, exactly."""
        return cls(blur_px=0.0, background=0.0, shot_noise=False, read_noise_e=0.0, saturation=2**62)

    def scaled(self, noise: float) -> CameraModel:
        """This camera with ``noise`` times its noise: read noise times ``noise`` and a signal ``noise**2``
        times weaker (so the shot noise's share grows by ``noise`` too); 0 turns both off."""
        if noise <= 0:
            return replace(self, shot_noise=False, read_noise_e=0.0)
        return replace(self, read_noise_e=self.read_noise_e * noise, electrons_per_ms=self.electrons_per_ms / noise**2)


@dataclass(frozen=True)
class Grid:
    """The pixel grid of a ``width`` x ``height`` (mm) sensor with ``nx`` x ``ny`` pixels."""

    width: float
    height: float
    nx: int
    ny: int

    @property
    def pitch(self) -> tuple[float, float]:
        return self.width / self.nx, self.height / self.ny

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Pixel-centre coordinates (mm) along local x (columns) and y (rows)."""
        px, py = self.pitch
        return (np.arange(self.nx) + 0.5) * px - self.width / 2, (np.arange(self.ny) + 0.5) * py - self.height / 2


def render(
    u: np.ndarray,
    v: np.ndarray,
    grid: Grid,
    camera: CameraModel,
    rng: np.random.Generator | None = None,
    launched: int | None = None,
):
    """The image (ny, nx) of counts for hits at local (u, v) mm (the rays that reached the sensor) of the
    ``launched`` rays (default: as many as hit): each ray carries its share of the beam's light."""
    image = np.zeros((grid.ny, grid.nx))
    if len(u):
        px, py = grid.pitch
        col = np.clip(((np.asarray(u) + grid.width / 2) / px).astype(int), 0, grid.nx - 1)
        row = np.clip(((np.asarray(v) + grid.height / 2) / py).astype(int), 0, grid.ny - 1)
        np.add.at(image, (row, col), camera.electrons_per_ms * camera.exposure_ms / (launched or len(u)))
    if camera.blur_px > 0:
        image = gaussian_filter(image, camera.blur_px, mode="constant")
    if camera.shot_noise:
        rng = rng or np.random.default_rng()
        image = rng.poisson(np.clip(image, 0, None)).astype(float)
    if camera.read_noise_e > 0:
        rng = rng or np.random.default_rng()
        image = image + rng.normal(0.0, camera.read_noise_e, image.shape)
    counts = image / camera.gain_e_per_count + camera.background
    return np.clip(np.round(counts) if camera.saturation <= FULL_SCALE else counts, 0, camera.saturation)


@dataclass
class SpotFit:
    """What :func:`fit_spot` measured: the state (mm), whether there was a beam, and how it decided."""

    state: np.ndarray  # [cx, cy, a, b], zeros without a beam
    beam: bool
    signal: float  # background-subtracted counts in the window
    iterations: int
    saturated: bool
    clipped: bool = False  # the spot reaches the sensor's edge: its moments are those of the part on it
    peak: float = float("nan")  # brightest pixel above the background, as a fraction of full scale


def fit_spot(
    image: np.ndarray, grid: Grid, min_signal: float, threshold_sigma: float = 4.0, saturation: float = FULL_SCALE
) -> SpotFit:
    """The spot of a camera image by ISO 11146 second moments (see the module docstring).

    ``min_signal``: fewer background-subtracted counts than this is "no beam" (a camera reading
    :meth:`CameraModel.full_signal` for the whole beam, times the beamline's ``min_arrived_fraction``,
    makes the camera's rule the twin's); ``threshold_sigma``: pixels are kept above the background by
    this many noise sigmas (the noise measured on the image's border).
    """
    image = np.asarray(image, float)
    border = np.concatenate([image[0], image[-1], image[:, 0], image[:, -1]])
    background = float(np.median(border))
    raw = image - background
    # only to find the spot (thresholds cut its tails): on a copy smoothed over a few pixels, so that
    # single-pixel noise spikes across a large sensor (4-sigma ones are dozens in a megapixel) do not
    # count as spot and drag the first moments far off
    smoothed = gaussian_filter(raw, DETECTION_BLUR_PX, mode="nearest")
    edge = np.concatenate([smoothed[0], smoothed[-1], smoothed[:, 0], smoothed[:, -1]])
    smoothed_noise = float(1.4826 * np.median(np.abs(edge - np.median(edge)))) or 1e-12
    signal = np.where(smoothed > threshold_sigma * smoothed_noise, raw, 0.0)
    saturated = bool((image >= saturation).any())  # a pixel at the ADC's full scale
    peak = (float(image.max()) - background) / max(saturation - background, 1e-12)
    x, y = grid.centres()
    total = signal.sum()
    if total < min_signal:
        return SpotFit(np.zeros(4), False, float(total), 0, saturated, peak=peak)
    window = np.ones_like(signal, bool)
    state = None
    for iteration in range(1, 21):
        if state is None:
            w = signal
        else:  # ISO 11146: all of the window, noise included, on a baseline from everything outside it
            outside = ~window
            offset = float(raw[outside].mean()) if outside.any() else 0.0
            w = (raw - offset) * window
        total = w.sum()
        if total < min_signal:
            return SpotFit(np.zeros(4), False, float(total), iteration, saturated, peak=peak)
        cx = (w.sum(0) * x).sum() / total
        cy = (w.sum(1) * y).sum() / total
        sxx = (w.sum(0) * (x - cx) ** 2).sum() / total
        syy = (w.sum(1) * (y - cy) ** 2).sum() / total
        if not (sxx > 0 and syy > 0):  # a noise-dominated window: no width to measure, so no beam
            return SpotFit(np.zeros(4), False, float(total), iteration, saturated, peak=peak)
        new = np.array([cx, cy, 2 * np.sqrt(sxx), 2 * np.sqrt(syy)])
        if state is not None and np.abs(new - state).max() < 1e-6:
            state = new
            break
        state = new
        # ISO 11146: integrate over three times the beam diameter (here: +-3 half-widths) around the centroid
        in_x = np.abs(x - cx) <= 3.0 * state[2]
        in_y = np.abs(y - cy) <= 3.0 * state[3]
        window = in_y[:, None] & in_x[None, :]
    # the measurement window (three half-widths around the centroid) reaches the sensor's edge
    clipped = bool(window[0].any() or window[-1].any() or window[:, 0].any() or window[:, -1].any())
    assert state is not None  # the loop ran at least once
    return SpotFit(state, True, float(total), iteration, saturated, clipped, peak)
