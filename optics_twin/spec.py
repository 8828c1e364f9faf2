"""The building blocks of the beamline file: number types with units and limits, poses, DOF ranges,
apertures, motion models and the fields every element has.

:mod:`optics_twin.schema` assembles the whole file from these and from the element and source types
that register themselves (:mod:`optics_twin.surfaces`, :mod:`optics_twin.source`); each type's own
fields live beside its physics. Units: lengths mm and angles degrees; a number may also be written as
a string with a unit (``"30 m"``, ``"3 mrad"``; :mod:`optics_twin.units`).
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal, cast

from pydantic import BaseModel, BeforeValidator, ConfigDict, Discriminator, Field, Tag, field_validator, model_validator

from optics_twin.units import parse_quantity

DOF_NAMES = ("x", "y", "z", "tilt_x", "tilt_y", "tilt_z")
DofName = Literal["x", "y", "z", "tilt_x", "tilt_y", "tilt_z"]
MAX_LENGTH = 1e6  # mm: no beamline on this planet is longer than a kilometre
MAX_RADIUS = 1e12  # mm: a radius of curvature may be far larger (a nearly flat mirror)
MAX_APERTURE = 1e4  # mm
MAX_TRANSLATION_RANGE = 1e3  # mm of motor travel
MAX_TILT_RANGE = 90.0  # degrees of motor travel
MAX_RAYS = 2**20

LengthUnits = BeforeValidator(lambda v: parse_quantity(v, "length"))
AngleUnits = BeforeValidator(lambda v: parse_quantity(v, "angle"))

# numbers must be written as numbers: strict refuses "1.0" (a quoted string) and true/false
Number = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-MAX_LENGTH, le=MAX_LENGTH)]
Finite = Annotated[float, LengthUnits, Field(strict=True, allow_inf_nan=False, ge=-MAX_LENGTH, le=MAX_LENGTH)]
"""A length in mm (or with a unit), within a kilometre either way."""
AngleDeg = Annotated[float, AngleUnits, Field(strict=True, allow_inf_nan=False, ge=-MAX_LENGTH, le=MAX_LENGTH)]
"""An angle in degrees (or with a unit)."""
PositiveLength = Annotated[float, LengthUnits, Field(strict=True, gt=0, allow_inf_nan=False, le=MAX_LENGTH)]
Radius = Annotated[float, LengthUnits, Field(strict=True, gt=0, allow_inf_nan=False, le=MAX_RADIUS)]
ApertureLength = Annotated[float, LengthUnits, Field(strict=True, gt=0, allow_inf_nan=False, le=MAX_APERTURE)]
Vector3 = tuple[Finite, Finite, Finite]
Vector2 = tuple[Finite, Finite]


class Strict(BaseModel):
    """A part of the file: unknown keys are errors, and the validated value never changes."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class PoseSpec(Strict):
    """Nominal position (mm) and tilts (degrees; x, then new y, then new z) of an element."""

    x: Finite = 0.0
    y: Finite = 0.0
    z: Finite = 0.0
    tilt_x: AngleDeg = 0.0
    tilt_y: AngleDeg = 0.0
    tilt_z: AngleDeg = 0.0

    def as_tuple(self) -> tuple[float, ...]:
        return tuple(getattr(self, name) for name in DOF_NAMES)


class DofRange(Strict):
    """An adjustable degree of freedom: offsets from nominal in ``range`` (mm or degrees)."""

    range: tuple[Number, Number]
    step: Annotated[float, Field(strict=True, gt=0, allow_inf_nan=False, le=MAX_LENGTH)] | None = None

    @field_validator("range")
    @classmethod
    def _ordered(cls, value):
        low, high = value
        if not low < high:
            raise ValueError(f"range [{low}, {high}] is inverted or empty: the low end must be below the high end")
        if not low <= 0 <= high:
            raise ValueError(f"range [{low}, {high}] must contain 0 (the nominal pose)")
        return value


def _dof_range(value: Any) -> Any:
    """Accept ``[low, high]`` as shorthand for ``{range: [low, high]}``."""
    if isinstance(value, list | tuple):
        return {"range": value}
    return value


def _with_units(field: Any, value: Any) -> Any:
    """A DOF's range and step with any units converted: degrees for tilts, mm for everything else."""
    if not isinstance(value, dict):
        return value
    kind = "angle" if str(field).startswith("tilt") else "length"
    out = dict(value)
    if isinstance(out.get("range"), list | tuple):
        out["range"] = [parse_quantity(v, kind) for v in out["range"]]
    if "step" in out:
        out["step"] = parse_quantity(out["step"], kind)
    return out


class CircularApertureSpec(Strict):
    diameter: ApertureLength
    center: Vector2 = (0.0, 0.0)


class RectangularApertureSpec(Strict):
    width: ApertureLength
    height: ApertureLength
    center: Vector2 = (0.0, 0.0)


def _aperture_kind(value: Any) -> str:
    if isinstance(value, dict) and "diameter" in value:
        return "circle"
    return "rectangle"


ApertureSpec = Annotated[
    Annotated[CircularApertureSpec, Tag("circle")] | Annotated[RectangularApertureSpec, Tag("rectangle")],
    Discriminator(_aperture_kind),
]

Row6 = tuple[Number, Number, Number, Number, Number, Number]


class MotionSpec(Strict):
    """How an element's motor DOFs move it: ``pose offset = matrix @ [dx, dy, dz, dtilt_x, dtilt_y, dtilt_z]``.

    Rows are the pose numbers that change (x, y, z in mm; tilt_x, tilt_y, tilt_z in degrees), columns
    the DOF offsets the motors are set to (same order and units). The identity (the default) means each
    motor moves exactly its own pose number. Columns of DOFs the element does not adjust are unused.
    """

    matrix: tuple[Row6, Row6, Row6, Row6, Row6, Row6]

    @classmethod
    def identity(cls) -> MotionSpec:
        rows = tuple(tuple(1.0 if r == c else 0.0 for c in range(6)) for r in range(6))
        return cls(matrix=cast("tuple[Row6, Row6, Row6, Row6, Row6, Row6]", rows))

    def is_identity(self) -> bool:
        return self.matrix == MotionSpec.identity().matrix


Spacing = Annotated[float, LengthUnits, Field(strict=True, gt=0, le=1e4, allow_inf_nan=False)]


class SlopeErrorSpec(Strict):
    """A mirror's height error: from ``file`` (with ``spacing`` and ``height_unit``), or generated from
    ``rms_slope`` (with ``psd_exponent``, ``seed``, ``spacing`` and ``length``)."""

    file: str | None = None  # relative to the beamline file's folder
    spacing: Spacing | tuple[Spacing, Spacing] = 1.0  # mm between samples (1-D), or [dx, dy] for a map
    height_unit: Literal["nm", "um", "mm"] = "nm"
    along: Literal["x", "y"] = "y"  # the axis of a 1-D profile (y: along the beam)
    rms_slope: Annotated[float, AngleUnits, Field(strict=True, gt=0, le=1.0, allow_inf_nan=False)] | None = None
    psd_exponent: Annotated[float, Field(strict=True, ge=0, le=6, allow_inf_nan=False)] = 2.0
    length: Annotated[float, LengthUnits, Field(strict=True, gt=0, le=1e5, allow_inf_nan=False)] | None = None
    seed: Annotated[int, Field(strict=True, ge=0)] = 0

    @model_validator(mode="after")
    def _one_source(self):
        if (self.file is None) == (self.rms_slope is None):
            raise ValueError("give either 'file' (a measured profile) or 'rms_slope' (a generated one), not both")
        if self.rms_slope is not None and not isinstance(self.spacing, float):
            raise ValueError("a generated profile is 1-D: give one 'spacing' (mm)")
        return self


ElementName = Annotated[str, Field(min_length=1, pattern=r"^[A-Za-z_][A-Za-z0-9_\-]*$")]


def _nonzero(value):
    if sum(v * v for v in value) < 1e-18:
        raise ValueError(f"{list(value)} has zero length: give a direction")
    return value


class GrazingSpec(Strict):
    """Orient a mirror from the beam: the chief ray arriving meets it at ``angle`` (degrees or with a unit)
    and leaves deflected by twice that towards ``towards`` (a global direction, e.g. up: [0, 1, 0])."""

    angle: Annotated[float, AngleUnits, Field(strict=True, gt=0, lt=90, allow_inf_nan=False)]
    towards: tuple[Number, Number, Number]

    _towards = field_validator("towards")(classmethod(lambda cls, v: _nonzero(v)))


class SquareToBeamSpec(Strict):
    """Orient an element (a detector, a slit) square to the chief ray arriving: its local z against the
    beam (light arrives on its +z side), its local y along ``up`` made square to the beam."""

    up: tuple[Number, Number, Number] = (0.0, 1.0, 0.0)

    _up = field_validator("up")(classmethod(lambda cls, v: _nonzero(v)))


class ElementBase(Strict):
    """Fields every element has. A type adds its own and says which of them are DOFs (``shape_dofs``)."""

    shape_dofs: ClassVar[tuple[str, ...]] = ()
    """Fields of the type (beside the six pose numbers) that ``adjust`` may name: a bender's radius,
    a slit's gap. Their DOF offsets are in the field's unit (mm). A type with any redeclares ``adjust``
    with them in its key's ``Literal`` (for the file's validation and the type checker alike)."""

    name: ElementName
    pose: PoseSpec = PoseSpec()
    along_beam: PositiveLength | None = None  # mm from the previous element along the chief ray (pose x, y, z add)
    aperture: ApertureSpec
    facing: Literal["+z", "-z"] = "+z"
    adjust: dict[DofName, DofRange] | None = None  # a type with shape DOFs redeclares it, naming them too
    fixed: bool | None = None
    # default: the identity (each motor moves its own pose number); "local": along and about the element's own axes
    motion: MotionSpec | Literal["local"] | None = None
    grazing: GrazingSpec | None = None  # the tilts from the arriving beam (pose tilts must then be 0)
    square_to_beam: SquareToBeamSpec | None = None  # likewise, square to the beam
    slope_error: SlopeErrorSpec | None = None  # a height error added to the surface (optics_twin.slope_errors)

    @field_validator("adjust", mode="before")
    @classmethod
    def _shorthand(cls, value):
        if isinstance(value, dict):
            return {k: _with_units(k, _dof_range(v)) for k, v in value.items()}
        return value

    def shape_target(self, field: str) -> str:
        """What the shape DOF ``field`` changes: "surface" (a bender) or "aperture" (a slit's gap)."""
        return "surface"

    def shape_value(self, field: str) -> float:
        """The nominal value (mm) of the shape DOF ``field``."""
        return float(getattr(self, field))

    def check_shape_range(self, field: str, low: float, high: float) -> str | None:
        """Why the shape DOF ``field`` may not range over offsets [low, high] (mm), or None if it may."""
        nominal = self.shape_value(field)
        if nominal + low <= 0:
            return (
                f"{nominal:g} {low:+g} = {nominal + low:g} mm at the low end: the value must stay > 0 "
                "(the type cannot turn convex or closed)"
            )
        return None
