"""Clear apertures: which hit points, in an element's local (x, y) plane, lie on the mirror.

An aperture is tested on the local x and y of the hit (its projection onto the vertex tangent plane),
as Zemax does for a surface's semi-diameter. Lengths are mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


def _per_config(value):
    """A size as given, or a (B,) tensor (one per configuration: a slit's gap as a DOF) as (B, 1)."""
    return value[:, None] if isinstance(value, torch.Tensor) and value.ndim == 1 else value


@dataclass(frozen=True)
class CircularAperture:
    """A round clear aperture of ``diameter`` (mm) centred at local ``center`` (x, y) (mm)."""

    diameter: float
    center: tuple[float, float] = (0.0, 0.0)

    def contains(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """Mask of points (mm) inside the aperture."""
        dx, dy = x - self.center[0], y - self.center[1]
        return dx * dx + dy * dy <= (0.5 * self.diameter) ** 2

    @property
    def half_extent(self) -> tuple[float, float]:
        """Half-width and half-height (mm) of the bounding box, for meshes and drawings."""
        return 0.5 * self.diameter, 0.5 * self.diameter


@dataclass(frozen=True)
class RectangularAperture:
    """A rectangular clear aperture ``width`` x ``height`` (mm, along local x and y), centred at ``center``.

    ``width`` and ``height`` may be (B,) tensors, one per configuration (a slit's gaps as DOFs)."""

    width: float
    height: float
    center: tuple[float, float] = (0.0, 0.0)

    def contains(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """Mask of points (mm) inside the aperture."""
        width, height = _per_config(self.width), _per_config(self.height)
        return ((x - self.center[0]).abs() <= 0.5 * width) & ((y - self.center[1]).abs() <= 0.5 * height)

    @property
    def half_extent(self) -> tuple[float, float]:
        """Half-width and half-height (mm)."""
        return 0.5 * self.width, 0.5 * self.height


Aperture = CircularAperture | RectangularAperture
