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

import numpy as np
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
    rows = [
        rotation[..., i, 0, None] * vectors[..., 0, :]
        + rotation[..., i, 1, None] * vectors[..., 1, :]
        + rotation[..., i, 2, None] * vectors[..., 2, :]
        for i in range(3)
    ]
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


def tilts_from_rotation(rotation) -> tuple[float, float, float]:
    """The tilts (degrees) of a local-to-global rotation (3, 3): ``R = Rx(a) @ Ry(b) @ Rz(c)``.

    ``b = asin(R[0, 2])``, ``a = atan2(-R[1, 2], R[2, 2])``, ``c = atan2(-R[0, 1], R[0, 0])``; exact to
    rounding for ``|b| < 90``. numpy in, floats out.
    """
    r = np.asarray(rotation, dtype=float)
    b = math.asin(max(-1.0, min(1.0, r[0, 2])))
    a = math.atan2(-r[1, 2], r[2, 2])
    c = math.atan2(-r[0, 1], r[0, 0])
    return math.degrees(a), math.degrees(b), math.degrees(c)


def _across(arriving, vector, name: str, meaning: str) -> tuple[np.ndarray, np.ndarray]:
    """The unit beam direction and ``vector`` made square to it and unit; ``ValueError`` if it is along it."""
    d = np.asarray(arriving, float) / np.linalg.norm(arriving)
    v = np.asarray(vector, float)
    v = v - (v @ d) * d
    if np.linalg.norm(v) < 1e-9:
        raise ValueError(f"{name} {list(vector)} is along the beam: it must say {meaning}")
    return d, v / np.linalg.norm(v)


def grazing_frame(arriving, towards, angle_deg: float):
    """The face frame (columns x, y, z: sagittal, meridional, normal) of a mirror the beam ``arriving``
    (a direction) meets at grazing ``angle_deg`` and leaves deflected by twice that towards ``towards``.

    With d the arriving direction and u ``towards`` made square to it: normal n = cos(t) u - sin(t) d,
    meridional y = cos(t) d + sin(t) u (along the mirror, downstream), sagittal x = y x n. Raises
    ``ValueError`` if ``towards`` is along the beam.
    """
    d, u = _across(arriving, towards, "'towards'", "to which side it is deflected")
    t = math.radians(angle_deg)
    n = math.cos(t) * u - math.sin(t) * d
    y = math.cos(t) * d + math.sin(t) * u
    return np.stack([np.cross(y, n), y, n], axis=1)


def square_frame(arriving, up):
    """The frame (columns x, y, z) of an element square to the beam ``arriving``: z against the beam
    (light meets its +z side), y along ``up`` made square to the beam, x = y x z. ``ValueError`` if
    ``up`` is along the beam."""
    d, y = _across(arriving, up, "'up'", "which way is up across it")
    z = -d
    return np.stack([np.cross(y, z), y, z], axis=1)


def local_motion_matrix(tilts_deg) -> np.ndarray:
    """The motion matrix (6, 6) of motors that move an element along its own axes, at its nominal tilts
    (degrees): translations ``R @ [dx, dy, dz]`` (R its rotation: exact, linear). Its rotation block is
    zero: turns about the element's own axes are composed exactly (:func:`turned_tilts`), as a linear
    change of the tilts is only first-order right (and badly so near tilt_y = 90 degrees, where a
    horizontally deflecting grazing mirror sits)."""
    matrix = np.zeros((6, 6))
    matrix[:3, :3] = rotation_matrix(torch.as_tensor(np.asarray(tilts_deg, float))).numpy()
    return matrix


def tilts_of(rotation: torch.Tensor) -> torch.Tensor:
    """:func:`tilts_from_rotation` in torch, batched and differentiable: (..., 3, 3) -> (..., 3) degrees."""
    b = torch.asin(torch.clamp(rotation[..., 0, 2], -1.0, 1.0))
    a = torch.atan2(-rotation[..., 1, 2], rotation[..., 2, 2])
    c = torch.atan2(-rotation[..., 0, 1], rotation[..., 0, 0])
    return torch.rad2deg(torch.stack([a, b, c], dim=-1))


def turned_tilts(tilts_deg: torch.Tensor, turns_deg: torch.Tensor) -> torch.Tensor:
    """The tilts (..., 3) degrees of an element at ``tilts_deg`` turned about its own x, then new y, then
    new z axes by ``turns_deg`` (..., 3) degrees: ``R(tilts) @ R(turns)``, exactly, differentiably."""
    return tilts_of(rotation_matrix(tilts_deg) @ rotation_matrix(turns_deg))
