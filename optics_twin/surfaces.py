"""Mirror surface shapes: sag, exact ray intersection and unit normal, in the element's face frame.

The *face frame* is the element's local frame (see :mod:`optics_twin.pose`) with local z multiplied by
the element's ``facing`` sign, so that in it the reflective face always looks towards +z and every
curved surface is concave towards +z. Light arrives from the +z side. A ray that reaches the surface
travelling along the normal (from behind) is reported by the tracer as lost on the back of the mirror.

All lengths are mm. Every method takes and returns torch tensors laid out as ``(B, 3, N)`` for points
and directions and ``(B, N)`` for scalars, and is differentiable. ``sag`` also accepts numpy arrays.

Intersections are solved analytically. To keep them accurate in float32 as well as float64, a ray is
first carried to the vertex tangent plane z = 0 and the quadratic is solved from there, where its
constant term has no cancellation between large numbers, with the numerically stable root pair
``q, c/q``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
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


def _nearest_forward(t0, candidates):
    """Pick, per ray, the smallest total distance ``t0 + t`` > 0 among ``(t, ok)`` candidates."""
    (t_a, ok_a), (t_b, ok_b) = candidates
    t_a, t_b = t0 + t_a, t0 + t_b
    ok_a, ok_b = ok_a & (t_a > 0), ok_b & (t_b > 0)
    take_b = ok_b & (~ok_a | (t_b < t_a))
    best = torch.where(take_b, t_b, t_a)
    ok = ok_a | ok_b
    return torch.where(ok, best, 0.0), ok


@dataclass(frozen=True)
class Surface:
    """Base class: a reflecting surface in its face frame (vertex at the origin, face towards +z)."""

    type_name: ClassVar[str] = ""

    def sag(self, x, y):
        """Surface height z (mm) above the vertex plane at local (x, y) (mm); numpy or torch."""
        raise NotImplementedError

    def intersect(self, o: torch.Tensor, d: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Distance ``t`` (mm) along unit directions ``d`` from origins ``o`` to the surface, and a hit mask."""
        raise NotImplementedError

    def normal(self, p: torch.Tensor) -> torch.Tensor:
        """Unit normal (B, 3, N) at surface points ``p``, pointing out of the reflective face (+z side)."""
        raise NotImplementedError


@dataclass(frozen=True)
class Plane(Surface):
    """A flat mirror: the plane z = 0."""

    type_name: ClassVar[str] = "plane"

    def sag(self, x, y):
        return x * 0.0

    def intersect(self, o, d):
        _, t0 = _shift_to_vertex_plane(o, d)
        hit = (d[:, 2].abs() >= 1e-12) & (t0 > 0)
        return torch.where(hit, t0, 0.0), hit

    def normal(self, p):
        zero = torch.zeros_like(p[:, 0])
        return torch.stack([zero, zero, zero + 1.0], dim=1)


@dataclass(frozen=True)
class Sphere(Surface):
    """A concave spherical mirror of radius ``radius`` (mm): centre of curvature at (0, 0, R).

    Only the cap on the vertex side of the centre (z < R) is the mirror; paraxial focal length R / 2.
    """

    radius: float
    type_name: ClassVar[str] = "concave"

    def sag(self, x, y):
        r2 = x * x + y * y
        sqrt = torch.sqrt if isinstance(r2, torch.Tensor) else np.sqrt
        return r2 / (self.radius + sqrt(self.radius**2 - r2))

    def intersect(self, o, d):
        p, t0 = _shift_to_vertex_plane(o, d)
        R = _per_config(self.radius, 2)
        b = _dot(d, p) - R * d[:, 2]
        c = _dot(p, p) - 2.0 * R * p[:, 2]
        return _nearest_forward(t0, _vertex_side(p, d, 1.0, b, c, R))  # a = |d|^2 = 1

    def normal(self, p):
        n = p * (-1.0 / _per_config(self.radius, 3))  # (centre - p) / R with the centre at (0, 0, R)
        return torch.stack([n[:, 0], n[:, 1], n[:, 2] + 1.0], dim=1)


@dataclass(frozen=True)
class Cylinder(Surface):
    """A concave cylindrical mirror of radius ``radius`` (mm) whose axis is parallel to local ``axis``.

    Flat (no power) along ``axis``; curved in the plane of the other local axis and z, with the
    centre line at z = R. Paraxial focal length R / 2 in the curved plane, infinite in the other.
    """

    radius: float
    axis: str = "x"
    type_name: ClassVar[str] = "cylindrical"

    @property
    def _curved(self) -> int:
        return 1 if self.axis == "x" else 0

    def sag(self, x, y):
        u = y if self.axis == "x" else x
        sqrt = torch.sqrt if isinstance(u, torch.Tensor) else np.sqrt
        return u * u / (self.radius + sqrt(self.radius**2 - u * u))

    def intersect(self, o, d):
        p, t0 = _shift_to_vertex_plane(o, d)
        R, k = _per_config(self.radius, 2), self._curved
        a = d[:, k] ** 2 + d[:, 2] ** 2
        b = d[:, k] * p[:, k] + d[:, 2] * (p[:, 2] - R)
        c = p[:, k] ** 2 + p[:, 2] ** 2 - 2.0 * R * p[:, 2]
        return _nearest_forward(t0, _vertex_side(p, d, a, b, c, R))

    def normal(self, p):
        k = self._curved
        R = _per_config(self.radius, 2)
        components = [torch.zeros_like(p[:, 0])] * 2 + [(R - p[:, 2]) / R]
        components[k] = -p[:, k] / R
        return torch.stack(components, dim=1)


@dataclass(frozen=True)
class Paraboloid(Surface):
    """A concave paraboloid z = (x^2 + y^2) / (4 f) with focus at (0, 0, f); ``focal_length`` f in mm.

    Used off-axis (the element's aperture centred away from the vertex) it is an off-axis parabolic
    collimator: rays from the focus leave parallel to the parent axis (local -z), and vice versa.
    """

    focal_length: float
    type_name: ClassVar[str] = "collimating"

    def sag(self, x, y):
        return (x * x + y * y) / (4.0 * self.focal_length)

    def intersect(self, o, d):
        p, t0 = _shift_to_vertex_plane(o, d)
        f = _per_config(self.focal_length, 2)
        a = d[:, 0] ** 2 + d[:, 1] ** 2
        b = d[:, 0] * p[:, 0] + d[:, 1] * p[:, 1] - 2.0 * f * d[:, 2]
        c = p[:, 0] ** 2 + p[:, 1] ** 2 - 4.0 * f * p[:, 2]
        t_small, t_large, ok_small, ok_large = _quadratic_roots(a, b, c)
        return _nearest_forward(t0, [(t_small, ok_small), (t_large, ok_large)])

    def normal(self, p):
        f = _per_config(self.focal_length, 2)
        scale = torch.rsqrt(1.0 + (p[:, 0] ** 2 + p[:, 1] ** 2) / (2.0 * f) ** 2)
        return torch.stack([-p[:, 0] * scale / (2.0 * f), -p[:, 1] * scale / (2.0 * f), scale], dim=1)


def _vertex_side(p, d, a, b, c, R):
    """Both roots of a sphere or cylinder, each kept only where its hit lies on the vertex side z < R."""
    t_small, t_large, ok_small, ok_large = _quadratic_roots(a, b, c)
    z_small = p[:, 2] + t_small * d[:, 2]
    z_large = p[:, 2] + t_large * d[:, 2]
    return [(t_small, ok_small & (z_small < R)), (t_large, ok_large & (z_large < R))]


SURFACE_TYPES: dict[str, type[Surface]] = {cls.type_name: cls for cls in (Plane, Sphere, Cylinder, Paraboloid)}
"""Surface classes keyed by the beamline YAML's element ``type``."""
