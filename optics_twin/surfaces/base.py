"""What every surface is: its face frame, the methods the tracer calls, and the helpers they share.

The *face frame* is the element's local frame (see :mod:`optics_twin.pose`) with local z multiplied by
the element's ``facing`` sign, so that in it the reflective face always looks towards +z and every
curved surface is concave towards +z. Light arrives from the +z side. A ray that reaches the surface
travelling along the normal (from behind) is reported by the tracer as lost on the back of the mirror.

All lengths are mm. Every method takes and returns torch tensors laid out as ``(B, 3, N)`` for points
and directions and ``(B, N)`` for scalars, and is differentiable. ``sag`` also accepts numpy arrays.
A surface's shape numbers (``shape_fields``) may be floats or ``(B,)`` tensors, one value per
configuration: a bender's radius, or calibration's fitted one.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import ClassVar

import torch

_TINY = 1e-300


def _per_config(value, ndim: int):
    """A surface number as given (a float or 0-d tensor), or a (B,) tensor of one value per configuration
    reshaped to broadcast against ``(B, ...)`` arrays of ``ndim`` dimensions: calibration traces a batch
    in which every configuration has its own radius or focal length."""
    if isinstance(value, torch.Tensor) and value.ndim == 1:
        return value.reshape(-1, *([1] * (ndim - 1)))
    return value


def _dot(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Per-ray dot product of (B, 3, N) vectors, (B, N); written out, as a strided sum is slow on CPU."""
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


def _shift_to_vertex_plane(o: torch.Tensor, d: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Carry rays to the plane z = 0; return the shifted origins and the distance travelled (mm)."""
    dz = d[:, 2]
    parallel = dz.abs() < 1e-12
    t0 = torch.where(parallel, 0.0, -o[:, 2] / torch.where(parallel, 1.0, dz))
    return o + t0[:, None] * d, t0


def _quadratic_roots(a: torch.Tensor | float, b: torch.Tensor, c: torch.Tensor):
    """Roots of ``a t^2 + 2 b t + c = 0`` (a >= 0) as ``(t_small, t_large, ok_small, ok_large)``.

    Stable (the pair ``c / q``, ``q / a`` with ``q = -b - sign(b) sqrt(b^2 - a c)``) and NaN-free:
    where a root does not exist (no real solution, or a = 0 for the second root) its value is a
    finite placeholder and its ok flag is False. Gradients stay finite everywhere.
    """
    disc = b * b - a * c
    real = disc >= 0
    sq = torch.sqrt(torch.where(disc > 0, disc, 1.0)) * (disc > 0)
    q = -b - torch.where(b >= 0, sq, -sq)
    q_nonzero = q.abs() > _TINY
    t_small = torch.where(q_nonzero, c / torch.where(q_nonzero, q, 1.0), 0.0)
    if isinstance(a, float):
        return t_small, q / a, real & q_nonzero, real
    a_pos = a > _TINY
    t_large = torch.where(a_pos, q / torch.where(a_pos, a, 1.0), 0.0)
    return t_small, t_large, real & q_nonzero, real & a_pos


def _nearest_forward(t0, candidates, p=None, d=None, inside=None):
    """Pick, per ray, the smallest total distance ``t0 + t`` > 0 among two ``(t, ok)`` candidates.

    With ``inside`` (the element's aperture test on local x, y, mm) a root on the mirror beats one beyond
    its edge, whichever is nearer: at grazing incidence a ray meets the surface's continuation outside
    the mirror first (from behind) and the mirror itself further on. ``p`` and ``d`` are the rays the
    candidates' ``t`` are measured along.
    """
    (t_a, ok_a), (t_b, ok_b) = candidates
    if inside is not None:
        in_a = inside(p[:, 0] + t_a * d[:, 0], p[:, 1] + t_a * d[:, 1])
        in_b = inside(p[:, 0] + t_b * d[:, 0], p[:, 1] + t_b * d[:, 1])
    t_a, t_b = t0 + t_a, t0 + t_b
    ok_a, ok_b = ok_a & (t_a > 0), ok_b & (t_b > 0)
    take_b = ok_b & (~ok_a | (t_b < t_a))
    if inside is not None:
        take_b = torch.where(ok_a & ok_b & (in_a != in_b), in_b, take_b)
    best = torch.where(take_b, t_b, t_a)
    ok = ok_a | ok_b
    return torch.where(ok, best, 0.0), ok


@dataclass(frozen=True)
class Surface:
    """Base class: a reflecting surface in its face frame (vertex at the origin, face towards +z).

    A subclass is one YAML ``type``: ``type_name`` names it, ``spec`` is its pydantic model (the file's
    fields, :class:`optics_twin.spec.ElementBase` plus its own), and :func:`register` adds it to the
    registry the schema and the beamline builder read, so a new shape is one module.
    """

    type_name: ClassVar[str] = ""
    spec: ClassVar[type | None] = None
    shape_fields: ClassVar[tuple[str, ...]] = ()
    """The surface's positive lengths (mm) that calibration may fit, in the spec's and the class's names."""
    reflects: ClassVar[bool] = True
    """False for an element that only passes or blocks light (a slit)."""
    needs_float64: ClassVar[bool] = False
    """True for the grazing-incidence shapes, whose micrometre sags over metres of beam float32 cannot
    hold (docs/physics.md, "Precision"): a beamline with one refuses float32."""

    @classmethod
    def from_spec(cls, spec) -> Surface:
        """The surface a validated element spec describes (the class's fields read from the spec's)."""
        return cls(**{f.name: getattr(spec, f.name) for f in fields(cls)})

    def with_shape(self, **values) -> Surface:
        """The same surface with some ``shape_fields`` replaced (floats, or (B,) tensors per configuration)."""
        return replace(self, **values)

    def shape(self) -> dict[str, float]:
        """The nominal values (mm) of ``shape_fields``."""
        return {name: getattr(self, name) for name in self.shape_fields}

    def sag(self, x, y):
        """Surface height z (mm) above the vertex plane at local (x, y) (mm); numpy or torch."""
        raise NotImplementedError

    def intersect(self, o: torch.Tensor, d: torch.Tensor, inside=None) -> tuple[torch.Tensor, torch.Tensor]:
        """Distance ``t`` (mm) along unit directions ``d`` from origins ``o`` to the surface, and a hit mask.

        ``inside(x, y)``: the element's aperture test (local mm), to prefer a root on the mirror over
        one on the surface's continuation beyond its edge where a ray meets both."""
        raise NotImplementedError

    def normal(self, p: torch.Tensor) -> torch.Tensor:
        """Unit normal (B, 3, N) at surface points ``p``, pointing out of the reflective face (+z side)."""
        raise NotImplementedError


SURFACE_TYPES: dict[str, type[Surface]] = {}
"""Surface classes keyed by the beamline YAML's element ``type``, in the order they registered."""


def register(cls: type[Surface]) -> type[Surface]:
    """Class decorator: add a surface type to :data:`SURFACE_TYPES` under its ``type_name``."""
    if cls.type_name in SURFACE_TYPES:
        raise ValueError(f"surface type {cls.type_name!r} is registered twice")
    SURFACE_TYPES[cls.type_name] = cls
    return cls
