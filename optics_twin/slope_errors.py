"""Figure (slope) errors: a measured or generated height profile added to a mirror's surface.

A mirror may carry ``slope_error``: heights h on a uniform grid in its local frame, either read from a
plain file (a measured profile, 1-D along the mirror or a 2-D map) or generated (a seeded random
profile with a given RMS slope error and power-spectral-density exponent, for studies and for domain
randomisation). The traced surface is ``z = sag(x, y) + h(x, y)``: its intersection with each ray is
solved by Newton's method from the unperturbed hit (:mod:`optics_twin.solvers`), and its normal comes
from the gradient of the sum, so a height error moves the hit point as well as turning the normal (a
perturbed normal alone is wrong where the height matters: long mirrors at grazing angles).

The grid is interpolated by a cubic B-spline (C2: smooth heights, slopes and curvatures), whose
coefficients scipy computes (``scipy.ndimage.spline_filter1d``, mirror boundaries); the spline is
evaluated in torch, differentiably. The grid is centred on the mirror's aperture centre; beyond its
ends the heights keep their edge values. Lengths mm, heights in the file in ``height_unit``, slopes
in the YAML in angle units (``"0.5 urad"``).

File formats: ``.npy`` (a 1-D or 2-D float array, no pickles) or ``.csv`` / ``.txt`` (numbers separated
by commas or spaces; one row or one column for a 1-D profile; for a 2-D map, rows run along local y
and columns along local x). ``spacing`` gives the grid step along the profile (1-D) or ``[dx, dy]``.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import torch
from scipy.ndimage import spline_filter1d

from optics_twin.errors import BeamlineError
from optics_twin.solvers import ray_surface_root
from optics_twin.spec import SlopeErrorSpec
from optics_twin.surfaces.base import Surface

MAX_PROFILE_BYTES = 64 * 2**20
MAX_PROFILE_POINTS = 4_000_000
HEIGHT_UNITS = {"nm": 1e-6, "um": 1e-3, "mm": 1.0}


def generate_profile(rms_slope_rad: float, psd_exponent: float, length: float, spacing: float, seed: int):
    """Heights (mm) on ``n`` points ``spacing`` mm apart over ``length`` mm: Gaussian random phases with a
    height power spectral density proportional to f^-psd_exponent, without the mean and the linear trend
    (a pitch error, not a figure error), scaled so the RMS slope is ``rms_slope_rad``. Seeded."""
    n = max(8, int(math.ceil(length / spacing)) + 1)
    rng = np.random.default_rng(seed)
    freqs = np.fft.rfftfreq(n, d=spacing)
    amplitude = np.zeros_like(freqs)
    amplitude[1:] = freqs[1:] ** (-0.5 * psd_exponent)
    spectrum = amplitude * (rng.standard_normal(freqs.size) + 1j * rng.standard_normal(freqs.size))
    heights = np.fft.irfft(spectrum, n=n)
    positions = np.arange(n) * spacing
    heights -= np.polyval(np.polyfit(positions, heights, 1), positions)
    slopes = np.gradient(heights, spacing)
    return heights * (rms_slope_rad / np.sqrt(np.mean(slopes**2)))


def read_profile_file(path: Path) -> np.ndarray:
    """A 1-D or 2-D float array from ``.npy`` or text; ``ValueError`` says what is wrong with it."""
    if not path.is_file():
        raise ValueError(f"cannot read {str(path)!r} (no such file)")
    if path.stat().st_size > MAX_PROFILE_BYTES:
        raise ValueError(f"{str(path)!r} is larger than {MAX_PROFILE_BYTES} bytes")
    if path.suffix == ".npy":
        with open(path, "rb") as handle:
            version = np.lib.format.read_magic(handle)
            header = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
            shape, _, dtype = header(handle)  # the size is checked before the array is read
        if dtype.kind not in "fiu" or int(np.prod(shape)) > MAX_PROFILE_POINTS:
            raise ValueError(f"{str(path)!r} must hold at most {MAX_PROFILE_POINTS} real numbers, got {dtype} {shape}")
        data = np.load(path, allow_pickle=False)
    else:
        text = path.read_text(errors="strict").replace(",", " ")
        rows = [line.split() for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]
        if not rows or len({len(r) for r in rows}) != 1:
            raise ValueError(f"{str(path)!r}: every row must have the same number of values")
        try:
            data = np.array(rows, dtype=float)
        except ValueError:
            raise ValueError(f"{str(path)!r}: holds something that is not a number") from None
    data = np.asarray(data, dtype=float)
    if data.ndim == 2 and 1 in data.shape:
        data = data.reshape(-1)
    if data.ndim not in (1, 2):
        raise ValueError(f"{str(path)!r}: a profile is 1-D or 2-D, got shape {data.shape}")
    if min(data.shape) < 4:
        raise ValueError(f"{str(path)!r}: needs 4 or more samples along each axis (a cubic spline), got {data.shape}")
    if not np.isfinite(data).all():
        raise ValueError(f"{str(path)!r}: holds NaN or infinite heights")
    return data


@dataclass(frozen=True)
class HeightProfile:
    """Heights (mm) on a uniform grid centred at ``center`` (local x, y, mm), as a cubic B-spline.

    ``coefficients``: the spline's coefficients, ``(ny, nx)`` (a 1-D profile along y has nx = 1, along x
    ny = 1), ``spacing``: (dx, dy) mm. ``amplitude``: the largest |height| (mm), for brackets.
    """

    coefficients: np.ndarray
    spacing: tuple[float, float]
    center: tuple[float, float]
    amplitude: float
    digest: str  # SHA-256 of the heights, for the beamline's physics hash

    @classmethod
    def from_heights(cls, heights: np.ndarray, along: str, spacing, center) -> HeightProfile:
        heights = np.asarray(heights, float)
        grid = heights.reshape(-1, 1) if heights.ndim == 1 and along == "y" else heights
        grid = grid.reshape(1, -1) if grid.ndim == 1 else grid
        step = (float(spacing), float(spacing)) if np.ndim(spacing) == 0 else (float(spacing[0]), float(spacing[1]))
        coefficients = grid.copy()
        for axis in (0, 1):
            if grid.shape[axis] > 1:
                coefficients = spline_filter1d(coefficients, order=3, axis=axis, mode="mirror")
        digest = hashlib.sha256(np.ascontiguousarray(grid).tobytes() + repr(step).encode()).hexdigest()
        return cls(coefficients, step, (float(center[0]), float(center[1])), float(np.abs(grid).max()), digest)

    def height(self, x: torch.Tensor, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """h(x, y) (mm) and its slopes dh/dx, dh/dy at local points (any matching shapes), differentiable."""
        c = torch.as_tensor(self.coefficients, dtype=x.dtype, device=x.device)
        ny, nx = c.shape
        if ny == 1 or nx == 1:  # a 1-D profile: four taps, not sixteen
            along_x = ny == 1
            line = _pad_edges(c)[2, :] if along_x else _pad_edges(c)[:, 2]
            u, step = (x, self.spacing[0]) if along_x else (y, self.spacing[1])
            w, dw, i = _weights(u, self.center[0] if along_x else self.center[1], step, line.numel() - 4)
            h = sum(w[a] * line[i + a + 2] for a in range(4))
            slope = sum(dw[a] * line[i + a + 2] for a in range(4)) / step
            zero = torch.zeros_like(h)
            return (h, slope, zero) if along_x else (h, zero, slope)
        wx, dwx, ix = _weights(x, self.center[0], self.spacing[0], nx)
        wy, dwy, iy = _weights(y, self.center[1], self.spacing[1], ny)
        padded = _pad_edges(c)
        h = torch.zeros_like(x)
        hx = torch.zeros_like(x)
        hy = torch.zeros_like(x)
        for a in range(4):
            for b in range(4):
                coef = padded[iy + a + 2, ix + b + 2]
                h = h + wy[a] * wx[b] * coef
                hx = hx + wy[a] * dwx[b] * coef
                hy = hy + dwy[a] * wx[b] * coef
        return h, hx / self.spacing[0], hy / self.spacing[1]


def _pad_edges(c: torch.Tensor) -> torch.Tensor:
    """Coefficients padded by 2 on every side with mirror symmetry about the edge samples (what
    ``spline_filter``'s mirror mode assumes); a single row or column is copied."""
    rows = [c]
    if c.shape[0] > 1:
        top, bottom = c[1:3].flip(0), c[-3:-1].flip(0)
        rows = [top, c, bottom]
    else:
        rows = [c.expand(2, -1), c, c.expand(2, -1)]
    c = torch.cat(rows, 0)
    if c.shape[1] > 1:
        c = torch.cat([c[:, 1:3].flip(1), c, c[:, -3:-1].flip(1)], 1)
    else:
        c = torch.cat([c.expand(-1, 2), c, c.expand(-1, 2)], 1)
    return c


def _weights(u: torch.Tensor, center: float, spacing: float, n: int):
    """Cubic B-spline weights (4 tensors) and their derivatives in grid units (zero beyond the grid, where
    heights keep their edge values) at coordinate ``u`` (mm), and each point's first coefficient's index
    (i - 1, before padding by 2)."""
    if n == 1:
        one, zero = torch.ones_like(u), torch.zeros_like(u)
        index = torch.full_like(u, -1, dtype=torch.long)
        return [zero, one, zero, zero], [zero, zero, zero, zero], index
    g = (u - center) * (1.0 / spacing) + 0.5 * (n - 1)
    inside = ((g >= 0) & (g <= n - 1)).to(u.dtype)
    g = g.clamp(0.0, n - 1.0)
    i = g.floor().clamp(max=n - 2)
    t = g - i
    s = 1.0 - t
    t2 = t * t
    w0, w3 = s * s * s / 6.0, t2 * t / 6.0
    w1 = 0.5 * t2 * t - t2 + 2.0 / 3.0
    dw0, dw3 = -0.5 * s * s * inside, 0.5 * t2 * inside
    dw1 = (1.5 * t2 - 2.0 * t) * inside
    return [w0, w1, 1.0 - w0 - w1 - w3, w3], [dw0, dw1, -(dw0 + dw1 + dw3), dw3], i.long() - 1


def build_profile(spec: SlopeErrorSpec, aperture, base_dir: Path, where: str) -> HeightProfile:
    """The height profile a validated ``slope_error`` describes, for a mirror with ``aperture``
    (its centre places the grid); errors are :class:`BeamlineError` naming ``where`` and the field."""
    center = aperture.center
    if spec.file is not None:
        path = (base_dir / spec.file) if not Path(spec.file).is_absolute() else Path(spec.file)
        try:
            heights = read_profile_file(path) * HEIGHT_UNITS[spec.height_unit]
        except (ValueError, OSError, UnicodeDecodeError) as error:
            raise BeamlineError(f"{where}, field 'slope_error.file': {error}") from None
        if heights.ndim == 2 and isinstance(spec.spacing, float):
            raise BeamlineError(f"{where}, field 'slope_error.spacing': a 2-D map needs [dx, dy] (mm)")
        if heights.ndim == 1 and not isinstance(spec.spacing, float):
            raise BeamlineError(f"{where}, field 'slope_error.spacing': a 1-D profile needs one spacing (mm)")
        return HeightProfile.from_heights(heights, spec.along, spec.spacing, center)
    extent = getattr(aperture, "diameter", None) or (aperture.height if spec.along == "y" else aperture.width)
    spacing, slope = float(spec.spacing), float(spec.rms_slope)  # type: ignore[arg-type]  # one spacing: validated
    length = spec.length if spec.length is not None else extent + 4.0 * spacing
    heights = generate_profile(math.radians(slope), spec.psd_exponent, length, spacing, spec.seed)
    return HeightProfile.from_heights(heights, spec.along, spec.spacing, center)


@dataclass(frozen=True)
class HeightMapped(Surface):
    """A surface ``base`` with a height error ``error`` added: ``z = base.sag(x, y) + h(x, y)``.

    Its intersection starts from the base surface's exact hit and solves the perturbed surface by Newton's
    method within a bracket of twice the error's amplitude; the normal is that of the sum. Shape numbers
    (a bender's radius) are the base's: :meth:`with_shape` bends the base and keeps the error.
    """

    base: Surface
    error: HeightProfile

    @property
    def type_name(self) -> str:  # type: ignore[override]
        return self.base.type_name

    @property
    def shape_fields(self) -> tuple[str, ...]:  # type: ignore[override]
        return self.base.shape_fields

    needs_float64: ClassVar[bool] = True  # nanometre heights

    def shape(self) -> dict[str, float]:
        return self.base.shape()

    def with_shape(self, **values) -> HeightMapped:
        return HeightMapped(self.base.with_shape(**values), self.error)

    def sag(self, x, y):
        if isinstance(x, torch.Tensor):
            return self.base.sag(x, y) + self.error.height(x, y)[0]
        xt, yt = torch.as_tensor(np.asarray(x, float)), torch.as_tensor(np.asarray(y, float))
        return np.asarray(self.base.sag(x, y)) + self.error.height(xt, yt)[0].numpy()

    def _base_grad(self, x, y):
        """The base surface's sag and slopes at (x, y): its own, or from its normal at the point on it."""
        if hasattr(self.base, "sag_grad"):
            return self.base.sag_grad(x, y)[:3]
        z = self.base.sag(x, y)
        n = self.base.normal(torch.stack([x, y, z], dim=1))
        return z, -n[:, 0] / n[:, 2], -n[:, 1] / n[:, 2]

    def sag_grad(self, x, y):
        z, gx, gy = self._base_grad(x, y)
        h, hx, hy = self.error.height(x, y)
        return z + h, gx + hx, gy + hy, torch.ones_like(x, dtype=torch.bool)

    def intersect(self, o, d, inside=None):
        if hasattr(self.base, "sag_grad"):  # a surface solved by Newton anyway: solve the sum directly
            return self.base.intersect(o, d, inside, sag_grad=self.sag_grad)
        t_base, hit = self.base.intersect(o, d, inside)
        p = o + t_base[:, None] * d
        _, gx, gy = self._base_grad(p[:, 0], p[:, 1])
        rate = (d[:, 2] - gx * d[:, 0] - gy * d[:, 1]).abs()  # how fast the ray sinks below the surface
        reach = (2.0 * self.error.amplitude + 1e-9) / torch.clamp(rate, min=1e-12)
        dt, solved = ray_surface_root(p, d, self.sag_grad, torch.zeros_like(reach), -reach, reach)
        hit = hit & solved
        return torch.where(hit, t_base + dt, t_base), hit

    def normal(self, p):
        _, gx, gy, _ = self.sag_grad(p[:, 0], p[:, 1])
        scale = torch.rsqrt(1.0 + gx * gx + gy * gy)
        return torch.stack([-gx * scale, -gy * scale, scale], dim=1)
