"""Six-degree-of-freedom poses: where an element sits and how it is turned.

A pose is six numbers ``(x, y, z, tilt_x, tilt_y, tilt_z)``: a position in mm in the global frame
and three tilts in degrees. The rotation follows Zemax's coordinate-break and non-sequential object
convention: tilt about x first, then about the *new* y, then about the *new* z (intrinsic rotations),
so the matrix that takes local coordinates to global ones is

    R = Rx(tilt_x) @ Ry(tilt_y) @ Rz(tilt_z),        p_global = R @ p_local + (x, y, z).

Each elementary rotation is right-handed: a positive tilt_x turns local +y towards +z. Local +z is the
element's surface normal at its vertex.

Everything here is torch, batched over leading dimensions and differentiable.
"""

from __future__ import annotations

import math

import torch

POSE_FIELDS = ("x", "y", "z", "tilt_x", "tilt_y", "tilt_z")
"""Names of the six pose numbers, in the order used by every pose array (mm, mm, mm, deg, deg, deg)."""


def _axis_rotation(angle_rad: torch.Tensor, axis: int) -> torch.Tensor:
    """Right-handed rotation by ``angle_rad`` (radians, any shape S) about a coordinate axis: (S, 3, 3)."""
    c, s = torch.cos(angle_rad), torch.sin(angle_rad)
    one, zero = torch.ones_like(c), torch.zeros_like(c)
    if axis == 0:
        rows = [(one, zero, zero), (zero, c, -s), (zero, s, c)]
    elif axis == 1:
        rows = [(c, zero, s), (zero, one, zero), (-s, zero, c)]
    else:
        rows = [(c, -s, zero), (s, c, zero), (zero, zero, one)]
    return torch.stack([torch.stack(r, dim=-1) for r in rows], dim=-2)


def rotation_matrix(tilts_deg: torch.Tensor) -> torch.Tensor:
    """Local-to-global rotation for tilts ``(..., 3)`` in degrees about x, then new y, then new z.

    Returns ``(..., 3, 3)``; its columns are the local x, y, z axes expressed in the global frame.
    """
    rad = tilts_deg * (math.pi / 180.0)
    rx = _axis_rotation(rad[..., 0], 0)
    ry = _axis_rotation(rad[..., 1], 1)
    rz = _axis_rotation(rad[..., 2], 2)
    return rx @ ry @ rz


def pose_to_frame(pose: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Split poses ``(..., 6)`` (mm and degrees) into a rotation ``(..., 3, 3)`` and origin ``(..., 3)`` mm."""
    return rotation_matrix(pose[..., 3:6]), pose[..., 0:3]


def _rotate(rotation: torch.Tensor, vectors: torch.Tensor) -> torch.Tensor:
    """``rotation (..., 3, 3) @ vectors (..., 3, N)``.

    Under ``torch.compile`` the product is written out component by component: inductor then fuses it
    with the ray arithmetic on either side into one loop, where a batched matmul is an external call
    that splits the loop and sends every intermediate array through memory.
    """
    if not torch.compiler.is_compiling():
        return rotation @ vectors
    rows = [sum(rotation[..., i, j, None] * vectors[..., j, :] for j in range(3)) for i in range(3)]
    return torch.stack(rows, dim=-2)


def to_local(points: torch.Tensor, rotation: torch.Tensor, origin: torch.Tensor) -> torch.Tensor:
    """Global points ``(B, 3, N)`` (mm) into the local frame of ``rotation (B, 3, 3)``, ``origin (B, 3)``."""
    return _rotate(rotation.transpose(-1, -2), points - origin[..., :, None])


def to_global(points: torch.Tensor, rotation: torch.Tensor, origin: torch.Tensor) -> torch.Tensor:
    """Local points ``(B, 3, N)`` (mm) back into the global frame: ``R @ p + origin``."""
    return _rotate(rotation, points) + origin[..., :, None]


def vectors_to_local(vectors: torch.Tensor, rotation: torch.Tensor) -> torch.Tensor:
    """Global direction vectors ``(B, 3, N)`` into the local frame (rotation only)."""
    return _rotate(rotation.transpose(-1, -2), vectors)


def vectors_to_global(vectors: torch.Tensor, rotation: torch.Tensor) -> torch.Tensor:
    """Local direction vectors ``(B, 3, N)`` back into the global frame (rotation only)."""
    return _rotate(rotation, vectors)
