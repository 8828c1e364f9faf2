"""The paper's mirror shapes: plane, sphere, cylinder and paraboloid, each solved in closed form.

To keep the intersections accurate in float32 as well as float64, a ray is first carried to the vertex
tangent plane z = 0 and the quadratic is solved from there, where its constant term has no cancellation
between large numbers, with the numerically stable root pair ``q, c/q``. Lengths are mm.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
import torch

from optics_twin.spec import DofRange, ElementBase, PositiveLength
from optics_twin.surfaces.base import (
    Surface,
    _dot,
    _nearest_forward,
    _per_config,
    _quadratic_roots,
    _shift_to_vertex_plane,
    register,
)


class PlaneSpec(ElementBase):
    type: Literal["plane"]


class ConcaveSpec(ElementBase):
    type: Literal["concave"]
    radius: PositiveLength


class CylindricalSpec(ElementBase):
    shape_dofs: ClassVar[tuple[str, ...]] = ("radius",)  # a bender
    adjust: dict[Literal["x", "y", "z", "tilt_x", "tilt_y", "tilt_z", "radius"], DofRange] | None = None  # type: ignore[assignment]
    type: Literal["cylindrical"]
    radius: PositiveLength
    axis: Literal["x", "y"]


class CollimatingSpec(ElementBase):
    type: Literal["collimating"]
    focal_length: PositiveLength


@register
@dataclass(frozen=True)
class Plane(Surface):
    """A flat mirror: the plane z = 0."""

    type_name: ClassVar[str] = "plane"
    spec: ClassVar[type] = PlaneSpec

    def sag(self, x, y):
        return x * 0.0

    def intersect(self, o, d, inside=None):
        _, t0 = _shift_to_vertex_plane(o, d)
        hit = (d[:, 2].abs() >= 1e-12) & (t0 > 0)
        return torch.where(hit, t0, 0.0), hit

    def normal(self, p):
        zero = torch.zeros_like(p[:, 0])
        return torch.stack([zero, zero, zero + 1.0], dim=1)


@register
@dataclass(frozen=True)
class Sphere(Surface):
    """A concave spherical mirror of radius ``radius`` (mm): centre of curvature at (0, 0, R).

    Only the cap on the vertex side of the centre (z < R) is the mirror; paraxial focal length R / 2.
    """

    radius: float
    type_name: ClassVar[str] = "concave"
    spec: ClassVar[type] = ConcaveSpec
    shape_fields: ClassVar[tuple[str, ...]] = ("radius",)

    def sag(self, x, y):
        r2 = x * x + y * y
        sqrt = torch.sqrt if isinstance(r2, torch.Tensor) else np.sqrt
        R = _per_config(self.radius, np.ndim(x))
        return r2 / (R + sqrt(R**2 - r2))

    def intersect(self, o, d, inside=None):
        p, t0 = _shift_to_vertex_plane(o, d)
        R = _per_config(self.radius, 2)
        b = _dot(d, p) - R * d[:, 2]
        c = _dot(p, p) - 2.0 * R * p[:, 2]
        return _nearest_forward(t0, _vertex_side(p, d, 1.0, b, c, R), p, d, inside)  # a = |d|^2 = 1

    def normal(self, p):
        n = p * (-1.0 / _per_config(self.radius, 3))  # (centre - p) / R with the centre at (0, 0, R)
        return torch.stack([n[:, 0], n[:, 1], n[:, 2] + 1.0], dim=1)


@register
@dataclass(frozen=True)
class Cylinder(Surface):
    """A concave cylindrical mirror of radius ``radius`` (mm) whose axis is parallel to local ``axis``.

    Flat (no power) along ``axis``; curved in the plane of the other local axis and z, with the
    centre line at z = R. Paraxial focal length R / 2 in the curved plane, infinite in the other.
    """

    radius: float
    axis: str = "x"
    type_name: ClassVar[str] = "cylindrical"
    spec: ClassVar[type] = CylindricalSpec
    shape_fields: ClassVar[tuple[str, ...]] = ("radius",)

    @property
    def _curved(self) -> int:
        return 1 if self.axis == "x" else 0

    def sag(self, x, y):
        u = y if self.axis == "x" else x
        sqrt = torch.sqrt if isinstance(u, torch.Tensor) else np.sqrt
        R = _per_config(self.radius, np.ndim(x))
        return u * u / (R + sqrt(R**2 - u * u))

    def intersect(self, o, d, inside=None):
        p, t0 = _shift_to_vertex_plane(o, d)
        R, k = _per_config(self.radius, 2), self._curved
        a = d[:, k] ** 2 + d[:, 2] ** 2
        b = d[:, k] * p[:, k] + d[:, 2] * (p[:, 2] - R)
        c = p[:, k] ** 2 + p[:, 2] ** 2 - 2.0 * R * p[:, 2]
        return _nearest_forward(t0, _vertex_side(p, d, a, b, c, R), p, d, inside)

    def normal(self, p):
        k = self._curved
        R = _per_config(self.radius, 2)
        components = [torch.zeros_like(p[:, 0])] * 2 + [(R - p[:, 2]) / R]
        components[k] = -p[:, k] / R
        return torch.stack(components, dim=1)


@register
@dataclass(frozen=True)
class Paraboloid(Surface):
    """A concave paraboloid z = (x^2 + y^2) / (4 f) with focus at (0, 0, f); ``focal_length`` f in mm.

    Used off-axis (the element's aperture centred away from the vertex) it is an off-axis parabolic
    collimator: rays from the focus leave parallel to the parent axis (local -z), and vice versa.
    """

    focal_length: float
    type_name: ClassVar[str] = "collimating"
    spec: ClassVar[type] = CollimatingSpec
    shape_fields: ClassVar[tuple[str, ...]] = ("focal_length",)

    def sag(self, x, y):
        return (x * x + y * y) / (4.0 * _per_config(self.focal_length, np.ndim(x)))

    def intersect(self, o, d, inside=None):
        p, t0 = _shift_to_vertex_plane(o, d)
        f = _per_config(self.focal_length, 2)
        a = d[:, 0] ** 2 + d[:, 1] ** 2
        b = d[:, 0] * p[:, 0] + d[:, 1] * p[:, 1] - 2.0 * f * d[:, 2]
        c = p[:, 0] ** 2 + p[:, 1] ** 2 - 4.0 * f * p[:, 2]
        t_small, t_large, ok_small, ok_large = _quadratic_roots(a, b, c)
        return _nearest_forward(t0, [(t_small, ok_small), (t_large, ok_large)], p, d, inside)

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
