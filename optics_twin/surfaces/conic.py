"""Focusing mirrors as beamline people specify them: source distance p, image distance q, grazing angle theta.

Each is the piece of a quadric around its *pole*, the point where the chief ray from the source meets it
at grazing angle theta; the pole is the face frame's origin, the surface's tangent plane there is z = 0,
and the beam runs along local +y (the meridional direction), arriving from the source at
``(0, -p cos theta, p sin theta)`` and, for the focusing types, leaving towards the image at
``(0, q cos theta, q sin theta)``; local x is sagittal. As xrt's ``EllipticalMirrorParam`` gives them:

* ``ellipsoidal``: the ellipsoid of revolution with those two foci, point to point in both planes;
* ``elliptic_cylinder``: the same ellipse in the y-z plane, flat along x (one mirror of a KB pair);
* ``paraboloidal``: with ``p`` only, the paraboloid with its focus at the source that sends the beam
  out parallel (collimating); with ``q`` only, the one that focuses a parallel beam to the image.

All are written ``z = X^T A X`` with A a symmetric 3 x 3 matrix (``F(X) = X^T A X - z`` is negative on
the reflective, concave side), so a ray's intersection is a quadratic, solved in closed form from the
vertex plane as for the sphere. The face side is where the normal ``(e_z - 2 A X)`` has a positive z,
which picks the mirror's sheet of the quadric (never its far wall). Precision: p and q are tens of
metres and the sag over a mirror micrometres, so float64 is needed (docs/physics.md, measured).
Paraxial radii at the pole (Coddington): meridional ``2 p q / ((p + q) sin theta)``, sagittal
``2 p q sin theta / (p + q)``. Lengths are mm, theta in degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, ClassVar, Literal

import numpy as np
import torch
from pydantic import Field, model_validator

from optics_twin.spec import AngleUnits, DofRange, ElementBase, PositiveLength
from optics_twin.surfaces.base import Surface, _nearest_forward, _quadratic_roots, _shift_to_vertex_plane, register

GrazingAngle = Annotated[float, AngleUnits, Field(strict=True, gt=0, lt=90, allow_inf_nan=False)]


class EllipsoidalSpec(ElementBase):
    shape_dofs: ClassVar[tuple[str, ...]] = ("p", "q")  # benders
    adjust: dict[Literal["x", "y", "z", "tilt_x", "tilt_y", "tilt_z", "p", "q"], DofRange] | None = None  # type: ignore[assignment]
    type: Literal["ellipsoidal"]
    p: PositiveLength  # source to pole (mm)
    q: PositiveLength  # pole to image (mm)
    theta: GrazingAngle  # grazing angle at the pole (degrees, or "3 mrad")


class EllipticCylinderSpec(EllipsoidalSpec):
    type: Literal["elliptic_cylinder"]  # type: ignore[assignment]


class ParaboloidalSpec(ElementBase):
    shape_dofs: ClassVar[tuple[str, ...]] = ("p", "q")
    adjust: dict[Literal["x", "y", "z", "tilt_x", "tilt_y", "tilt_z", "p", "q"], DofRange] | None = None  # type: ignore[assignment]
    type: Literal["paraboloidal"]
    p: PositiveLength | None = None  # collimating: the source's distance (mm); the beam leaves parallel
    q: PositiveLength | None = None  # focusing: the image's distance (mm) for a parallel beam arriving
    theta: GrazingAngle

    @model_validator(mode="after")
    def _one_side(self):
        if (self.p is None) == (self.q is None):
            raise ValueError("give exactly one of p (a collimating paraboloid) or q (a focusing one)")
        return self

    def check_shape_range(self, field: str, low: float, high: float) -> str | None:
        if getattr(self, field) is None:
            return f"this paraboloid has no {field} (it is {'focusing' if field == 'p' else 'collimating'})"
        return super().check_shape_range(field, low, high)


def _scalar(value, like: torch.Tensor) -> torch.Tensor:
    """A shape number as a (B or 1,) tensor of ``like``'s dtype and device."""
    v = torch.as_tensor(value, dtype=like.dtype, device=like.device)
    return v.reshape(-1)


def ellipse_matrix(p, q, theta_deg: float, revolution: bool, dtype=torch.float64, device=None) -> torch.Tensor:
    """A (B, 3, 3) of ``z = X^T A X`` for the ellipse with foci at the source (p) and image (q), mm.

    The ellipse in the y-z plane is ``(X - C)^T M (X - C) = 1`` with centre C, semi-axes a = (p + q) / 2
    along the focal axis u and b = sqrt(p q) sin(theta) across it; the ellipsoid of revolution adds
    x^2 / b^2. Through the pole (the origin) that is ``X^T M X - 2 (M C) . X = 0``, and (M C) is along z,
    so dividing by 2 (M C)_z gives A. Differentiable in p and q (tensors of shape (B,) or floats).
    """
    p = torch.as_tensor(p, dtype=dtype, device=device).reshape(-1)
    q = torch.as_tensor(q, dtype=dtype, device=device).reshape(-1)
    p, q = torch.broadcast_tensors(p, q)
    c, s = math.cos(math.radians(theta_deg)), math.sin(math.radians(theta_deg))
    a2 = 0.25 * (p + q) ** 2
    b2 = p * q * s * s
    uy, uz = (p + q) * c, (q - p) * s
    norm = torch.sqrt(uy * uy + uz * uz)
    uy, uz = uy / norm, uz / norm
    cy, cz = 0.5 * (q - p) * c, 0.5 * (p + q) * s
    inv_a2, inv_b2 = 1.0 / a2, 1.0 / b2
    m_yy = uy * uy * inv_a2 + (1 - uy * uy) * inv_b2
    m_zz = uz * uz * inv_a2 + (1 - uz * uz) * inv_b2
    m_yz = uy * uz * (inv_a2 - inv_b2)
    m_xx = inv_b2 if revolution else torch.zeros_like(inv_b2)
    scale = 1.0 / (2.0 * (m_yz * cy + m_zz * cz))  # 1 / (2 (M C)_z)
    zero = torch.zeros_like(p)
    rows = [
        torch.stack([m_xx * scale, zero, zero], -1),
        torch.stack([zero, m_yy * scale, m_yz * scale], -1),
        torch.stack([zero, m_yz * scale, m_zz * scale], -1),
    ]
    return torch.stack(rows, -2)


def parabola_matrix(distance, theta_deg: float, collimating: bool, dtype=torch.float64, device=None) -> torch.Tensor:
    """A (B, 3, 3) of ``z = X^T A X`` for the paraboloid with its focus at the source (collimating) or
    at the image (focusing) ``distance`` mm from the pole: ``(I - w w^T) / (4 distance sin theta)`` with w
    the direction of the parallel beam on the focus's side (the paraboloid's axis)."""
    f = torch.as_tensor(distance, dtype=dtype, device=device).reshape(-1)
    c, s = math.cos(math.radians(theta_deg)), math.sin(math.radians(theta_deg))
    w = torch.tensor([0.0, c, s] if collimating else [0.0, -c, s], dtype=dtype, device=device)
    shape = torch.eye(3, dtype=dtype, device=device) - torch.outer(w, w)
    return shape[None] / (4.0 * f * s)[:, None, None]


class _Quadric(Surface):
    """A surface ``z = X^T A X`` through the origin, tangent to z = 0 there (subclasses give A)."""

    needs_float64: ClassVar[bool] = True

    def matrix(self, dtype=torch.float64, device=None) -> torch.Tensor:
        """(B or 1, 3, 3) A, mm^-1."""
        raise NotImplementedError

    def sag(self, x, y):
        """The height z (mm) of the face's sheet at (x, y): the smaller root of A_zz z^2 + (2 (A_xz x
        + A_yz y) - 1) z + (A_xx x^2 + 2 A_xy x y + A_yy y^2) = 0, written as c / q (no cancellation).
        numpy (x, y any shape) or torch ((B, N), or any shape for a surface without per-configuration numbers)."""
        if not isinstance(x, torch.Tensor):
            return self.sag(torch.as_tensor(np.asarray(x, float)), torch.as_tensor(np.asarray(y, float))).numpy()
        A = self.matrix(x.dtype, x.device)
        A = A[0] if A.shape[0] == 1 else A.reshape(-1, *([1] * (x.ndim - 1)), 3, 3)
        b = A[..., 0, 2] * x + A[..., 1, 2] * y - 0.5
        c = A[..., 0, 0] * x * x + 2 * A[..., 0, 1] * x * y + A[..., 1, 1] * y * y
        disc = torch.clamp(b * b - A[..., 2, 2] * c, min=0.0)
        return c / (-b + torch.sqrt(disc))

    def intersect(self, o, d, inside=None):
        p, t0 = _shift_to_vertex_plane(o, d)
        A = self.matrix(o.dtype, o.device)  # (B or 1, 3, 3)
        Ad = torch.einsum("bij,bjn->bin", A.expand(p.shape[0], 3, 3), d)
        Ap = torch.einsum("bij,bjn->bin", A.expand(p.shape[0], 3, 3), p)
        a = (d * Ad).sum(1)
        b = (p * Ad).sum(1) - 0.5 * d[:, 2]
        c = (p * Ap).sum(1)
        t_small, t_large, ok_small, ok_large = _quadratic_roots(a, b, c)  # a >= 0: A is positive semidefinite
        face_small = self._on_face(p + t_small[:, None] * d, A)
        face_large = self._on_face(p + t_large[:, None] * d, A)
        return _nearest_forward(t0, [(t_small, ok_small & face_small), (t_large, ok_large & face_large)], p, d, inside)

    @staticmethod
    def _on_face(x: torch.Tensor, A: torch.Tensor) -> torch.Tensor:
        """Whether points (B, 3, N) lie on the mirror's sheet: the face normal e_z - 2 A X points up."""
        return 1.0 - 2.0 * torch.einsum("bj,bjn->bn", A[:, 2, :].expand(x.shape[0], 3), x) > 0

    def normal(self, p):
        A = self.matrix(p.dtype, p.device)
        n = -2.0 * torch.einsum("bij,bjn->bin", A.expand(p.shape[0], 3, 3), p)
        n = torch.stack([n[:, 0], n[:, 1], n[:, 2] + 1.0], dim=1)
        return n * torch.rsqrt((n * n).sum(1, keepdim=True))


@register
@dataclass(frozen=True)
class Ellipsoid(_Quadric):
    """The ellipsoid of revolution imaging a source ``p`` mm before the pole onto ``q`` mm after it,
    met at grazing angle ``theta`` (degrees); ``p`` and ``q`` may be (B,) tensors (a bender)."""

    p: float
    q: float
    theta: float
    type_name: ClassVar[str] = "ellipsoidal"
    spec: ClassVar[type] = EllipsoidalSpec
    shape_fields: ClassVar[tuple[str, ...]] = ("p", "q")

    def matrix(self, dtype=torch.float64, device=None):
        return ellipse_matrix(self.p, self.q, self.theta, True, dtype, device)


@register
@dataclass(frozen=True)
class EllipticCylinder(Ellipsoid):
    """The elliptic cylinder (flat along local x) imaging ``p`` onto ``q`` in the y-z plane: a KB mirror."""

    type_name: ClassVar[str] = "elliptic_cylinder"
    spec: ClassVar[type] = EllipticCylinderSpec

    def matrix(self, dtype=torch.float64, device=None):
        return ellipse_matrix(self.p, self.q, self.theta, False, dtype, device)


@register
@dataclass(frozen=True)
class Paraboloidal(_Quadric):
    """A paraboloid of revolution at grazing angle ``theta`` (degrees): collimating a source ``p`` mm
    before the pole, or (``p`` None) focusing a parallel beam ``q`` mm after it."""

    theta: float
    p: float | None = None
    q: float | None = None
    type_name: ClassVar[str] = "paraboloidal"
    spec: ClassVar[type] = ParaboloidalSpec
    shape_fields: ClassVar[tuple[str, ...]] = ("p", "q")

    def shape(self) -> dict[str, float]:
        return {k: v for k, v in super().shape().items() if v is not None}

    def matrix(self, dtype=torch.float64, device=None):
        collimating = self.p is not None
        return parabola_matrix(self.p if collimating else self.q, self.theta, collimating, dtype, device)
