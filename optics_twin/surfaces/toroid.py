"""The toroidal mirror of grazing-incidence beamlines: meridional radius R along the beam, sagittal r across.

In the face frame the beam runs along local +y (the meridional direction) and local x is sagittal. The
surface is the exact torus swept by the sagittal circle (radius r, centre at z = r) about the axis
parallel to x through (0, 0, R):

    z = R - sqrt((R - r + sqrt(r^2 - x^2))^2 - y^2),

a circle of radius R in the y-z plane and of radius r in the x-z plane. Its intersection with a ray is a
quartic, solved by :func:`optics_twin.solvers.ray_surface_root` from the osculating paraboloid's hit
``z = x^2 / (2 r) + y^2 / (2 R)``. Names and convention as xrt's ``ToroidMirror`` (R meridional, r
sagittal, local y along the beam, z the normal); xrt's own surface is parabolic along the beam,
``z = y^2 / (2 R) + r - sqrt(r^2 - x^2)``, which differs from the torus by about y^4 / (8 R^3) (1 nm at
y = 150 mm, R = 38 m). Focal lengths at grazing angle theta: f_m = R sin(theta) / 2 in the meridional
plane, f_s = r / (2 sin(theta)) in the sagittal one. Lengths are mm.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
import torch

from optics_twin.solvers import ray_surface_root
from optics_twin.spec import DofRange, ElementBase, Radius
from optics_twin.surfaces.base import Surface, _per_config, _quadratic_roots, _shift_to_vertex_plane, register


class ToroidalSpec(ElementBase):
    shape_dofs: ClassVar[tuple[str, ...]] = ("R", "r")  # benders
    adjust: dict[Literal["x", "y", "z", "tilt_x", "tilt_y", "tilt_z", "R", "r"], DofRange] | None = None  # type: ignore[assignment]
    type: Literal["toroidal"]
    R: Radius  # meridional radius (mm), along local y
    r: Radius  # sagittal radius (mm), along local x


@register
@dataclass(frozen=True)
class Toroid(Surface):
    """The exact torus with meridional radius ``R`` (along local y) and sagittal radius ``r`` (along x), mm."""

    needs_float64: ClassVar[bool] = True

    R: float
    r: float
    type_name: ClassVar[str] = "toroidal"
    spec: ClassVar[type] = ToroidalSpec
    shape_fields: ClassVar[tuple[str, ...]] = ("R", "r")

    def sag(self, x, y):
        if isinstance(x, torch.Tensor):
            return self._sag_grad(x, y, _per_config(self.R, x.ndim), _per_config(self.r, x.ndim))[0]
        x, y = np.asarray(x, float), np.asarray(y, float)
        s = np.sqrt(np.maximum(self.r**2 - x * x, 0.0))
        r_minus_s = x * x / (self.r + s)
        a = self.R - r_minus_s
        q = np.sqrt(np.maximum(a * a - y * y, 0.0))
        return (r_minus_s * (self.R + a) + y * y) / (self.R + q)

    @staticmethod
    def _sag_grad(x, y, R, r):
        """Sag, its x and y slopes, and where the torus is defined, written without cancellation: with
        s = sqrt(r^2 - x^2), A = R - (r - s) and Q = sqrt(A^2 - y^2), r - s = x^2 / (r + s) and
        z = R - Q = ((R - A)(R + A) + y^2) / (R + Q)."""
        rest = r * r - x * x
        defined = rest > 0
        s = torch.sqrt(torch.where(defined, rest, torch.ones_like(rest)))
        r_minus_s = x * x / (r + s)  # r - s, without cancellation (r may be 1e12 mm: a cylinder)
        a = R - r_minus_s
        rest_q = a * a - y * y
        defined = defined & (rest_q > 0) & (a > 0)
        q = torch.sqrt(torch.where(defined, rest_q, torch.ones_like(rest_q)))
        sag = (r_minus_s * (R + a) + y * y) / (R + q)
        gx = a * x / (q * s)
        gy = y / q
        return sag, gx, gy, defined

    def sag_grad(self, x, y):
        return self._sag_grad(x, y, _per_config(self.R, 2), _per_config(self.r, 2))

    def intersect(self, o, d, inside=None, sag_grad=None):
        """As :meth:`Surface.intersect`; ``sag_grad`` solves a perturbed surface instead (a height error
        added to this one: :class:`optics_twin.slope_errors.HeightMapped`), from the same start."""
        p, t0 = _shift_to_vertex_plane(o, d)
        R, r = _per_config(self.R, 2), _per_config(self.r, 2)
        # the osculating paraboloid z = x^2/(2r) + y^2/(2R): its nearer root starts Newton
        a = d[:, 0] ** 2 / (2 * r) + d[:, 1] ** 2 / (2 * R)
        b = p[:, 0] * d[:, 0] / (2 * r) + p[:, 1] * d[:, 1] / (2 * R) - 0.5 * d[:, 2]
        c = p[:, 0] ** 2 / (2 * r) + p[:, 1] ** 2 / (2 * R)
        t_near, t_far, ok_near, ok_far = _quadratic_roots(a, b, c)
        a_pos = a > 1e-300
        # where the ray is highest above the osculating paraboloid: before it lies the continuation of the
        # surface, met from behind; Newton's steps stay between there and the vertex plane
        top = torch.where(a_pos, -b / torch.where(a_pos, a, torch.ones_like(a)), torch.full_like(a, -1e7))
        descending = d[:, 2] < 0
        guess = torch.where(ok_near & (t_near <= 0), t_near, torch.zeros_like(t_near))
        lo = torch.minimum(top, guess)
        hi = torch.zeros_like(lo) if sag_grad is None else torch.full_like(lo, 1e-3)  # a height error may dip below
        t, hit = ray_surface_root(p, d, sag_grad or self.sag_grad, guess, lo, hi)
        if inside is not None:
            # a ray still below the surface where it enters the mirror's area met the mirror from behind
            # first: where that entry (the osculating paraboloid's far root) lies on the mirror, report
            # it, and the tracer loses the ray there as it does for every other shape
            back = ok_far & (t_far < t) & inside(p[:, 0] + t_far * d[:, 0], p[:, 1] + t_far * d[:, 1])
            t = torch.where(back, t_far, t)
            hit = hit | back
        total = t0 + t
        hit = hit & descending & (total > 0)
        return torch.where(hit, total, torch.zeros_like(total)), hit

    def normal(self, p):
        _, gx, gy, _ = self.sag_grad(p[:, 0], p[:, 1])
        scale = torch.rsqrt(1.0 + gx * gx + gy * gy)
        return torch.stack([-gx * scale, -gy * scale, scale], dim=1)
