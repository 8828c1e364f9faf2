"""Light sources: where rays start and which way they go, sampled deterministically or with a seed.

Three kinds of source, each a YAML ``type`` registered in :data:`SOURCE_TYPES` with its fields:

* :class:`GaussianBeam`, a laser. Its rays sample the Gaussian beam's phase space at the waist:
  transverse positions with standard deviation w0 / 2 and ray angles with standard deviation
  theta / 2, independent, where w0 is the 1/e^2 intensity radius and theta the 1/e^2 far-field
  half-angle. The second moments of such a ray bundle propagate exactly as the Gaussian beam's do
  through any paraxial system (w(z)^2 = w0^2 + theta^2 z^2 in free space), so the 2-sigma spot the
  tracer reports is the beam's 1/e^2 radius.
* :class:`PointSource`, a point or fibre emitter with a cone of directions (uniform in solid angle,
  or Gaussian with the cone half-angle as its 1/e^2 half-angle), optionally from a round core.
* :class:`SynchrotronSource`, an undulator or bending-magnet source as a source calculation gives it:
  Gaussian in position and in angle, with separate RMS size and divergence horizontally and vertically
  (the figures a user copies from SPECTRA or xrt's GeometricSource: ``dx``, ``dz``, ``dxprime``,
  ``dzprime``), independent (no correlation between position and angle at the source point).

Every type also takes ``waist_after`` (mm): its phase space is then the one that far on along the beam
(a waist downstream: a converging beam), the rays starting on the source's plane
(:func:`move_to_source_plane`, applied by the beamline that draws the rays).

Sampling is deterministic by default: a scrambled Sobol' sequence with a fixed scramble, mapped
through the inverse normal CDF, so the same beamline gives the same rays and the same state bit for
bit (an aligner sees no sampling noise), and the moments converge much faster than with random rays.
``seed=<int>`` draws pseudo-random rays instead, reproducibly. Positions are mm, angles in the
constructor are degrees; rays come out as numpy float64 arrays ``(N, 3)`` in the global frame.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, fields
from typing import Annotated, ClassVar, Literal

import numpy as np
import torch
from pydantic import Field, field_validator
from scipy.special import ndtri
from scipy.stats import qmc

from optics_twin.spec import MAX_APERTURE, AngleUnits, ApertureLength, LengthUnits, Strict, Vector3

_QMC_SCRAMBLE_SEED = 20240517  # fixed, so deterministic sampling is the same everywhere


def _nonzero_direction(value):
    if sum(v * v for v in value) < 1e-18:
        raise ValueError(f"direction {list(value)} has zero length: give the way the beam leaves the source")
    return value


HalfAngle = Annotated[float, AngleUnits, Field(strict=True, gt=0, lt=90, allow_inf_nan=False)]
SmallAngle = Annotated[float, AngleUnits, Field(strict=True, ge=0, lt=90, allow_inf_nan=False)]
SourceSize = Annotated[float, LengthUnits, Field(strict=True, ge=0, le=MAX_APERTURE, allow_inf_nan=False)]


class _SourceSpec(Strict):
    position: Vector3 = (0.0, 0.0, 0.0)
    direction: Vector3 = (0.0, 0.0, 1.0)
    # mm along ``direction`` from ``position`` to the plane where the phase space above is given (the
    # waist): positive, a beam converging to a waist downstream; negative, one diverging from a waist
    # upstream. Rays start on the plane through ``position`` square to ``direction``. None: 0.
    waist_after: Annotated[float, LengthUnits, Field(strict=True, allow_inf_nan=False, ge=-1e6, le=1e6)] | None = None

    _direction = field_validator("direction")(classmethod(lambda cls, v: _nonzero_direction(v)))


class GaussianSourceSpec(_SourceSpec):
    type: Literal["gaussian"]
    waist: ApertureLength
    divergence: SmallAngle


class PointSourceSpec(_SourceSpec):
    type: Literal["point"]
    half_angle: HalfAngle | tuple[HalfAngle, HalfAngle]  # degrees; a pair makes an elliptical cone
    profile: Literal["gaussian", "uniform"] = "gaussian"
    core_diameter: SourceSize = 0.0


class SynchrotronSourceSpec(_SourceSpec):
    type: Literal["synchrotron"]
    size: tuple[SourceSize, SourceSize]  # RMS (1 sigma) [horizontal, vertical], mm or with a unit ("12 um")
    divergence: tuple[SmallAngle, SmallAngle]  # RMS [horizontal, vertical], degrees or with a unit ("5 urad")
    up: Vector3 = (0.0, 1.0, 0.0)  # the vertical; must not be along the beam

    @field_validator("up")
    @classmethod
    def _not_along(cls, value, info):
        direction = np.asarray(info.data.get("direction", (0.0, 0.0, 1.0)), float)
        up = np.asarray(value, float)
        if np.linalg.norm(up) < 1e-9:
            raise ValueError(f"up {list(value)} has zero length: give the vertical direction")
        if np.linalg.norm(np.cross(up / np.linalg.norm(up), direction / np.linalg.norm(direction))) < 1e-6:
            raise ValueError(f"up {list(value)} is along the beam: it must say which way is vertical across it")
        return value


def uniform_samples(n: int, dim: int, seed: int | None = None) -> np.ndarray:
    """``(n, dim)`` points in the open unit cube: scrambled Sobol' when ``seed`` is None, else seeded random."""
    if seed is None:
        sampler = qmc.Sobol(d=dim, scramble=True, seed=_QMC_SCRAMBLE_SEED)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # balance warning for n not a power of two
            u = sampler.random(n)
    else:
        u = np.random.default_rng(seed).random((n, dim))
    return np.clip(u, 1e-12, 1.0 - 1e-12)


def transverse_frame(direction) -> np.ndarray:
    """Orthonormal ``(e1, e2, e3)`` as rows with e3 along ``direction``; for +z it is (x, y, z)."""
    e3 = np.asarray(direction, dtype=float)
    e3 = e3 / np.linalg.norm(e3)
    up = np.array([0.0, 1.0, 0.0]) if abs(e3[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(up, e3)
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(e3, e1), e3])


def _directions_from_angles(frame: np.ndarray, ax: np.ndarray, ay: np.ndarray) -> np.ndarray:
    """Unit directions at angles ``ax``, ``ay`` (radians) from e3 towards e1 and e2."""
    local = np.stack([np.tan(ax), np.tan(ay), np.ones_like(ax)], axis=1)
    local /= np.linalg.norm(local, axis=1, keepdims=True)
    return local @ frame


@dataclass(frozen=True)
class GaussianBeam:
    """A laser: Gaussian beam with its waist at ``position`` (mm) travelling along ``direction``.

    ``waist`` is the 1/e^2 intensity radius w0 at the waist (mm); ``divergence`` the 1/e^2 far-field
    half-angle (degrees), lambda / (pi w0) for a diffraction-limited beam.
    """

    position: tuple[float, float, float]
    direction: tuple[float, float, float]
    waist: float
    divergence: float
    spec: ClassVar[type] = GaussianSourceSpec

    def rays(self, n: int, seed: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``n`` ray origins and unit directions, each ``(n, 3)`` (mm, global frame)."""
        g = ndtri(uniform_samples(n, 4, seed))
        frame = transverse_frame(self.direction)
        sigma_r = 0.5 * self.waist
        sigma_a = 0.5 * math.radians(self.divergence)
        origins = np.asarray(self.position, float) + (sigma_r * g[:, 0:1]) * frame[0] + (sigma_r * g[:, 1:2]) * frame[1]
        return origins, _directions_from_angles(frame, sigma_a * g[:, 2], sigma_a * g[:, 3])


@dataclass(frozen=True)
class PointSource:
    """A point or fibre emitter at ``position`` (mm) whose cone is centred on ``direction``.

    ``half_angle`` (degrees) is the cone's edge for ``profile="uniform"`` (uniform in solid angle) or
    its 1/e^2 intensity half-angle for ``profile="gaussian"``; a pair ``(along e1, along e2)`` of the
    transverse frame (:func:`transverse_frame`) makes an elliptical cone, as a laser diode emits.
    ``core_diameter`` (mm, default 0) spreads the emission uniformly over a disc across the chief ray,
    like a multimode fibre's core.
    """

    position: tuple[float, float, float]
    direction: tuple[float, float, float]
    half_angle: float | tuple[float, float]
    profile: str = "gaussian"
    core_diameter: float = 0.0
    spec: ClassVar[type] = PointSourceSpec

    def rays(self, n: int, seed: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``n`` ray origins and unit directions, each ``(n, 3)`` (mm, global frame)."""
        u = uniform_samples(n, 4, seed)
        frame = transverse_frame(self.direction)
        alpha_1, alpha_2 = (math.radians(a) for a in np.broadcast_to(self.half_angle, 2))
        if self.profile == "gaussian":
            g = ndtri(u[:, 0:2])
            directions = _directions_from_angles(frame, 0.5 * alpha_1 * g[:, 0], 0.5 * alpha_2 * g[:, 1])
        else:  # uniform in solid angle inside the cone; an elliptical cone is the round one stretched
            alpha = max(alpha_1, alpha_2)
            cos_t = 1.0 - u[:, 0] * (1.0 - math.cos(alpha))
            tan_t = np.sqrt(1.0 - cos_t**2) / cos_t
            phi = 2.0 * math.pi * u[:, 1]
            scale_1, scale_2 = math.tan(alpha_1) / math.tan(alpha), math.tan(alpha_2) / math.tan(alpha)
            local = np.stack([scale_1 * tan_t * np.cos(phi), scale_2 * tan_t * np.sin(phi), np.ones_like(tan_t)], 1)
            directions = (local / np.linalg.norm(local, axis=1, keepdims=True)) @ frame
        r = 0.5 * self.core_diameter * np.sqrt(u[:, 2])
        phi = 2.0 * math.pi * u[:, 3]
        origins = (
            np.asarray(self.position, float)
            + (r * np.cos(phi))[:, None] * frame[0]
            + (r * np.sin(phi))[:, None] * frame[1]
        )
        return origins, directions


@dataclass(frozen=True)
class SynchrotronSource:
    """An undulator or bending-magnet source at ``position`` (mm) emitting along ``direction``.

    ``size`` is the RMS (one sigma) source size ``(horizontal, vertical)`` in mm and ``divergence`` the
    RMS angular spread ``(horizontal, vertical)`` in degrees, each Gaussian and independent. ``up`` is the
    vertical: the vertical axis is ``up`` made square to the beam, the horizontal one ``vertical x
    direction`` (for a beam along +z with y up, horizontal is +x). As in xrt's GeometricSource, the two
    angles are the direction cosines along the horizontal and vertical axes.
    """

    position: tuple[float, float, float]
    direction: tuple[float, float, float]
    size: tuple[float, float]
    divergence: tuple[float, float]
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    spec: ClassVar[type] = SynchrotronSourceSpec

    def frame(self) -> np.ndarray:
        """``(e_h, e_v, e3)`` as rows: horizontal, vertical, along the beam (unit vectors, global)."""
        e3 = np.asarray(self.direction, float) / np.linalg.norm(self.direction)
        up = np.asarray(self.up, float)
        e_v = up - (up @ e3) * e3
        e_v /= np.linalg.norm(e_v)
        return np.stack([np.cross(e_v, e3), e_v, e3])

    def rays(self, n: int, seed: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``n`` ray origins and unit directions, each ``(n, 3)`` (mm, global frame)."""
        g = ndtri(uniform_samples(n, 4, seed))
        frame = self.frame()
        (sx, sy), (ax, ay) = self.size, np.radians(self.divergence)
        origins = np.asarray(self.position, float) + (sx * g[:, 0:1]) * frame[0] + (sy * g[:, 1:2]) * frame[1]
        a, c = ax * g[:, 2], ay * g[:, 3]
        along = np.sqrt(np.clip(1.0 - a * a - c * c, 0.0, None))
        return origins, a[:, None] * frame[0] + c[:, None] * frame[1] + along[:, None] * frame[2]


Source = GaussianBeam | PointSource | SynchrotronSource


def move_to_source_plane(origins: np.ndarray, directions: np.ndarray, beam_direction, waist_after: float) -> np.ndarray:
    """Ray origins ``(N, 3)`` (mm), sampled about the source's position, placed on the waist's plane
    ``waist_after`` mm further along ``beam_direction`` and carried along their own ``directions`` back
    to the source's plane (square to the beam through its position)."""
    e3 = np.asarray(beam_direction, float) / np.linalg.norm(beam_direction)
    along = directions @ e3  # cosine of each ray with the beam axis, > 0
    return origins + waist_after * (e3[None, :] - directions / along[:, None])


SOURCE_TYPES: dict[str, type] = {"gaussian": GaussianBeam, "point": PointSource, "synchrotron": SynchrotronSource}
"""Source classes keyed by the beamline YAML's source ``type``; each has its ``spec``."""


def source_from_spec(spec) -> Source:
    """The source a validated source spec describes."""
    cls = SOURCE_TYPES[spec.type]
    return cls(**{f.name: getattr(spec, f.name) for f in fields(cls)})


def _up_vector(direction) -> np.ndarray:
    """The helper axis of :func:`transverse_frame` for ``direction`` (ŷ, or x̂ within 26° of ±y)."""
    e3 = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    return np.array([0.0, 1.0, 0.0]) if abs(e3[1]) < 0.9 else np.array([1.0, 0.0, 0.0])


def _torch_frame(direction: torch.Tensor, up: np.ndarray) -> torch.Tensor:
    """:func:`transverse_frame` in torch for directions (B, 3): frames (B, 3, 3) with rows e1, e2, e3."""
    e3 = direction / torch.linalg.norm(direction, dim=-1, keepdim=True)
    up_t = torch.as_tensor(up, dtype=direction.dtype, device=direction.device).expand_as(e3)
    e1 = torch.linalg.cross(up_t, e3, dim=-1)
    e1 = e1 / torch.linalg.norm(e1, dim=-1, keepdim=True)
    return torch.stack([e1, torch.linalg.cross(e3, e1, dim=-1), e3], dim=1)


def _torch_vertical_frame(direction: torch.Tensor, up) -> torch.Tensor:
    """:meth:`SynchrotronSource.frame` in torch for directions (B, 3): frames (B, 3, 3), rows e_h, e_v, e3."""
    e3 = direction / torch.linalg.norm(direction, dim=-1, keepdim=True)
    up_t = torch.as_tensor(np.asarray(up, float), dtype=direction.dtype, device=direction.device).expand_as(e3)
    e_v = up_t - (up_t * e3).sum(-1, keepdim=True) * e3
    e_v = e_v / torch.linalg.norm(e_v, dim=-1, keepdim=True)
    return torch.stack([torch.linalg.cross(e_v, e3, dim=-1), e_v, e3], dim=1)


def _torch_directions(frame: torch.Tensor, ax: torch.Tensor, ay: torch.Tensor) -> torch.Tensor:
    """Unit directions (B, N, 3) at angles ``ax``, ``ay`` (B, N) radians from e3 towards e1 and e2."""
    local = torch.stack([torch.tan(ax), torch.tan(ay), torch.ones_like(ax)], dim=-1)
    return (local / torch.linalg.norm(local, dim=-1, keepdim=True)) @ frame


def differentiable_rays(
    source: Source, n: int, seed: int | None = None, dtype=torch.float64, device=None, **overrides
) -> tuple[torch.Tensor, torch.Tensor]:
    """The rays of ``source`` as torch origins (mm) and unit directions, differentiable in its numbers.

    The same samples and formulas as ``source.rays(n, seed)`` (agreeing to rounding), but any of the
    source's fields may be given as a torch tensor in ``overrides`` (``position`` (3,) mm, ``direction``
    (3,), ``waist`` mm, ``divergence`` deg for a :class:`GaussianBeam`; ``half_angle`` (2,) deg and
    ``core_diameter`` mm for a :class:`PointSource`; ``size`` (2,) mm and ``divergence`` (2,) deg for a
    :class:`SynchrotronSource`), and gradients flow to them: what calibrating a
    source needs. Overrides with a leading batch dimension B (``position`` (B, 3), ``waist`` (B,), ...)
    give every configuration its own source and rays of shape (B, 3, n); otherwise they are (3, n). The
    transverse frame's helper axis is the one of the source's own direction, so a small change of
    direction moves the frame smoothly.
    """
    up = _up_vector(source.direction)
    scalars = () if isinstance(source, SynchrotronSource) else ("waist", "divergence", "core_diameter")
    batched = any(isinstance(v, torch.Tensor) and v.ndim == (1 if k in scalars else 2) for k, v in overrides.items())

    def value(name, default, vector: bool) -> torch.Tensor:
        v = overrides.get(name, default)
        v = v if isinstance(v, torch.Tensor) else torch.as_tensor(np.asarray(v, float), dtype=dtype, device=device)
        return v.reshape(-1, v.shape[-1]) if vector else v.reshape(-1, 1)  # (B or 1, k) / (B or 1, 1)

    position = value("position", source.position, True)[:, None, :]  # (B, 1, 3)
    if isinstance(source, SynchrotronSource):
        frame = _torch_vertical_frame(value("direction", source.direction, True), source.up)
    else:
        frame = _torch_frame(value("direction", source.direction, True), up)  # (B, 3, 3)
    u_np = uniform_samples(n, 4, seed)
    if isinstance(source, SynchrotronSource):
        g = torch.as_tensor(ndtri(u_np), dtype=dtype, device=device)
        size = value("size", source.size, True)  # (B or 1, 2) mm
        angle = torch.deg2rad(value("divergence", source.divergence, True))
        origins = (
            position
            + (size[:, 0:1] * g[:, 0])[..., None] * frame[:, None, 0]
            + (size[:, 1:2] * g[:, 1])[..., None] * frame[:, None, 1]
        )
        a, c = angle[:, 0:1] * g[:, 2], angle[:, 1:2] * g[:, 3]
        along = torch.sqrt(torch.clamp(1.0 - a * a - c * c, min=0.0))
        directions = (
            a[..., None] * frame[:, None, 0] + c[..., None] * frame[:, None, 1] + along[..., None] * frame[:, None, 2]
        )
    elif isinstance(source, GaussianBeam):
        g = torch.as_tensor(ndtri(u_np), dtype=dtype, device=device)
        sigma_r = 0.5 * value("waist", source.waist, False)  # (B, 1)
        sigma_a = 0.5 * torch.deg2rad(value("divergence", source.divergence, False))
        origins = (
            position
            + (sigma_r * g[:, 0])[..., None] * frame[:, None, 0]
            + (sigma_r * g[:, 1])[..., None] * frame[:, None, 1]
        )
        directions = _torch_directions(frame, sigma_a * g[:, 2], sigma_a * g[:, 3])
    else:
        u = torch.as_tensor(u_np, dtype=dtype, device=device)
        alphas = torch.deg2rad(value("half_angle", np.broadcast_to(source.half_angle, 2).astype(float), True))
        alpha_1, alpha_2 = alphas[:, 0:1], alphas[:, 1:2]  # (B, 1)
        if source.profile == "gaussian":
            g = torch.as_tensor(ndtri(u_np[:, 0:2]), dtype=dtype, device=device)
            directions = _torch_directions(frame, 0.5 * alpha_1 * g[:, 0], 0.5 * alpha_2 * g[:, 1])
        else:
            alpha = torch.maximum(alpha_1, alpha_2)
            cos_t = 1.0 - u[:, 0] * (1.0 - torch.cos(alpha))
            tan_t = torch.sqrt(1.0 - cos_t**2) / cos_t
            phi = 2.0 * math.pi * u[:, 1]
            scale_1, scale_2 = torch.tan(alpha_1) / torch.tan(alpha), torch.tan(alpha_2) / torch.tan(alpha)
            local = torch.stack(
                [scale_1 * tan_t * torch.cos(phi), scale_2 * tan_t * torch.sin(phi), torch.ones_like(tan_t)], -1
            )
            directions = (local / torch.linalg.norm(local, dim=-1, keepdim=True)) @ frame
        r = 0.5 * value("core_diameter", source.core_diameter, False) * torch.sqrt(u[:, 2])
        phi = 2.0 * math.pi * u[:, 3]
        origins = (
            position
            + (r * torch.cos(phi))[..., None] * frame[:, None, 0]
            + (r * torch.sin(phi))[..., None] * frame[:, None, 1]
        )
    batch = max(origins.shape[0], directions.shape[0])
    origins = origins.transpose(1, 2).expand(batch, 3, n)  # (B, 3, n)
    directions = directions.transpose(1, 2).expand(batch, 3, n)
    if not batched:
        return origins[0], directions[0]
    return origins, directions
