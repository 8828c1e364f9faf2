"""A slit: a rectangular opening in a plane that passes the rays inside it and blocks the rest.

The opening is the element's ``aperture`` (``width`` x ``height`` along local x and y, centred at its
``center``), in the plane z = 0 of the element's frame; light may cross it either way and nothing is
reflected. Its blades are motors too: ``adjust`` may name ``width`` and ``height`` (the gaps, mm) beside
the pose (``x`` and ``y`` move the opening's centre), so the beam can be cut and the cut moved; a pair of
blades sits at ``centre -+ gap / 2``. Lengths are mm.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

from pydantic import model_validator

from optics_twin.spec import DofRange, ElementBase, RectangularApertureSpec
from optics_twin.surfaces.base import register
from optics_twin.surfaces.quadric import Plane


class SlitSpec(ElementBase):
    shape_dofs: ClassVar[tuple[str, ...]] = ("width", "height")  # the gaps
    adjust: dict[Literal["x", "y", "z", "tilt_x", "tilt_y", "tilt_z", "width", "height"], DofRange] | None = None  # type: ignore[assignment]
    type: Literal["slit"]

    @model_validator(mode="after")
    def _rectangular(self):
        if not isinstance(self.aperture, RectangularApertureSpec):
            raise ValueError("a slit's aperture is its rectangular opening: give width and height, not a diameter")
        return self

    def shape_target(self, field: str) -> str:
        return "aperture"

    def shape_value(self, field: str) -> float:
        return float(getattr(self.aperture, field))


@register
@dataclass(frozen=True)
class Slit(Plane):
    """The opening's plane z = 0, crossed from either side; the tracer passes rays unchanged."""

    type_name: ClassVar[str] = "slit"
    spec: ClassVar[type] = SlitSpec
    reflects: ClassVar[bool] = False
