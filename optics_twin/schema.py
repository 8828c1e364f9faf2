"""The beamline YAML schema and its validation, with errors that name the file, the element and the field.

The reference for users is ``docs/beamline-yaml.md``; this module is its executable form. Validation
is pydantic (types, required fields, unknown keys, positivity); the few rules that span fields
(duplicate names, ``adjust`` versus ``fixed``) are checked after it. Every failure is raised as one
:class:`BeamlineError` whose message lists each problem on its own line as
``<file>: element 'm1' (elements[2]), field 'radius': <what is wrong>``.

Units: lengths mm, angles degrees, everywhere in the file.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, Union

import yaml
from pydantic import Field, ValidationError, field_validator

from optics_twin.errors import BeamlineError
from optics_twin.source import SOURCE_TYPES
from optics_twin.spec import (
    DOF_NAMES,
    MAX_APERTURE,
    MAX_RAYS,
    MAX_TILT_RANGE,
    MAX_TRANSLATION_RANGE,
    CircularApertureSpec,
    DofRange,
    ElementBase,
    MotionSpec,
    Number,
    PoseSpec,
    PositiveLength,
    RectangularApertureSpec,
    SquareToBeamSpec,
)
from optics_twin.spec import Strict as _Strict
from optics_twin.surfaces import SURFACE_TYPES

MAX_FILE_BYTES = 1_000_000
MAX_NESTING = 20
MAX_NODES = 1_000_000  # values in a file once its YAML aliases are expanded (a 1 MB file of real fields has far fewer)

__all__ = [  # the file format's names, wherever they are defined
    "DOF_NAMES",
    "MAX_APERTURE",
    "MAX_RAYS",
    "BeamlineError",
    "BeamlineSpec",
    "CircularApertureSpec",
    "DetectorSpec",
    "DofRange",
    "ElementSpec",
    "MotionSpec",
    "PoseSpec",
    "ReadoutSpec",
    "RectangularApertureSpec",
    "SourceSpec",
    "parse_beamline",
    "read_beamline",
]


def _element_union():
    specs = tuple(cls.spec for cls in SURFACE_TYPES.values())
    return Annotated[Union[specs], Field(discriminator="type")]  # noqa: UP007 (a union built from the registry)


if TYPE_CHECKING:  # the registry's union is built at run time; to a type checker every element is an ElementBase
    ElementSpec = ElementBase
    SourceSpec = Any
else:
    ElementSpec = _element_union()
ELEMENT_TYPES = tuple(SURFACE_TYPES)


def _source_union():
    specs = tuple(cls.spec for cls in SOURCE_TYPES.values())
    return Annotated[Union[specs], Field(discriminator="type")]  # noqa: UP007 (a union built from the registry)


if not TYPE_CHECKING:
    SourceSpec = _source_union()


Vector4 = tuple[Number, Number, Number, Number]


class ReadoutSpec(_Strict):
    """The measurement model of the spot readout: reported ``[cx, cy, a, b] = scale * traced + offset``.

    ``scale`` is dimensionless, ``offset`` in mm, each per component. The traced state is the hits'
    centre and 2-sigma half-widths; a camera's or a program's spot fit may report other widths (an RMS
    radius, a fitted Gaussian's sigma, a pixel scale that is off): this says how, without bending the
    geometry to imitate it. Default: scale 1 and offset 0.
    """

    scale: Vector4 = (1.0, 1.0, 1.0, 1.0)
    offset: Vector4 = (0.0, 0.0, 0.0, 0.0)
    # {DOF name: [dcx, dcy, da, db]}: mm of reported state per unit of that DOF (mm or degree), added to
    # ``scale * traced + offset``. An empirical, motor-dependent correction of what the camera reports,
    # for a response the geometry does not reproduce (calibration fits it for the semi-axes only).
    dof_slopes: dict[str, Vector4] | None = None
    # what cx, cy are: the mean of the hits ("centroid", the default, as a camera's moments give it) or
    # where the source's chief ray meets the sensor ("chief_ray", as a ray tracer's chief-ray readout or
    # a Gaussian beam's pilot ray gives it; for an aberrated beam the two differ). None: centroid.
    centre: Literal["centroid", "chief_ray"] | None = None

    @field_validator("scale")
    @classmethod
    def _positive(cls, value):
        if not all(v > 0 for v in value):
            raise ValueError(f"scale {list(value)} must be > 0 in every component")
        return value

    def is_identity(self) -> bool:
        no_slopes = not self.dof_slopes or all(v == (0.0, 0.0, 0.0, 0.0) for v in self.dof_slopes.values())
        centroid = self.centre in (None, "centroid")
        return self.scale == (1.0, 1.0, 1.0, 1.0) and self.offset == (0.0, 0.0, 0.0, 0.0) and no_slopes and centroid


class DetectorSpec(_Strict):
    name: str = "detector"
    pose: PoseSpec = PoseSpec()
    along_beam: PositiveLength | None = None  # as for elements
    width: PositiveLength
    height: PositiveLength
    pixels: (
        tuple[
            Annotated[int, Field(strict=True, gt=0, le=100_000)], Annotated[int, Field(strict=True, gt=0, le=100_000)]
        ]
        | None
    ) = None
    facing: Literal["+z", "-z"] | None = None  # the sensitive side; None: light counts from either side
    square_to_beam: SquareToBeamSpec | None = None  # tilts from the arriving chief ray (pose tilts must be 0)
    min_arrived_fraction: Annotated[float, Field(strict=True, gt=0, le=1)] = 0.05
    readout: ReadoutSpec | None = None  # default: the traced state as it is


class BeamlineSpec(_Strict):
    name: str
    description: str = ""
    source: SourceSpec
    elements: Annotated[list[ElementSpec], Field(min_length=1)]
    detector: DetectorSpec
    rays: Annotated[int, Field(strict=True, ge=16, le=MAX_RAYS)] = 4096
    calibration: dict[str, Any] | None = None  # provenance written by optics_twin.calibrate; not read by the physics


_TAGS = set(ELEMENT_TYPES) | {"circle", "rectangle"} | set(SOURCE_TYPES)


def _where(raw: dict, loc: tuple) -> tuple[str, str]:
    """Turn a pydantic location into ("element 'm1' (elements[2])", "radius")."""
    parts = list(loc)
    if parts[:1] == ["elements"] and len(parts) > 1 and isinstance(parts[1], int):
        idx = parts[1]
        items = raw.get("elements") or []
        name = items[idx].get("name") if idx < len(items) and isinstance(items[idx], dict) else None
        where = f"element {name!r} (elements[{idx}])" if name else f"elements[{idx}]"
        parts = parts[2:]
    elif parts and parts[0] in ("source", "detector"):
        where, parts = str(parts[0]), parts[1:]
    else:
        where = "top level"
    field = ".".join(str(p) for p in parts if p not in _TAGS and p != "[key]")
    return where, field or "type"


def _format_errors(path: str, raw: dict, error: ValidationError) -> str:
    lines = []
    for err in error.errors():
        where, field = _where(raw, err["loc"])
        message = err["msg"].removeprefix("Value error, ")
        if err["type"] == "union_tag_invalid" and "type" in field:
            message = f"unknown type {err['input'].get('type')!r}; expected one of {', '.join(ELEMENT_TYPES)}"
        elif err["type"] == "union_tag_invalid":
            message = f"unknown type; {message}"
        elif err["type"] == "missing":
            message = "missing (required)"
        elif err["type"] == "extra_forbidden":
            message = "unknown field"
        elif err["type"] in ("float_type", "int_type") and isinstance(err.get("input"), str):
            message = f"a number is needed, got the string {err['input']!r} (write numbers without quotes)"
        elif err["type"] in ("float_type", "int_type") and isinstance(err.get("input"), bool):
            message = f"a number is needed, got {str(err['input']).lower()}"
        lines.append(f"{path}: {where}, field '{field}': {message}")
    return "\n".join(lines)


def _check_cross_fields(path: str, spec: BeamlineSpec) -> None:
    seen: dict[str, int] = {}
    problems = []
    for idx, element in enumerate(spec.elements):
        where = f"{path}: element {element.name!r} (elements[{idx}])"
        if element.name in seen:
            problems.append(f"{where}, field 'name': duplicate element name (also elements[{seen[element.name]}])")
        seen.setdefault(element.name, idx)
        if element.name == spec.detector.name:
            problems.append(f"{where}, field 'name': same name as the detector")
        if element.adjust is None and element.fixed is None:
            problems.append(f"{where}, field 'adjust': declare the adjustable DOFs (adjust) or 'fixed: true'")
        elif element.adjust and element.fixed:
            problems.append(f"{where}, field 'fixed': an element with 'adjust' cannot be 'fixed: true'")
        elif element.adjust is not None and not element.adjust:
            problems.append(f"{where}, field 'adjust': empty; list DOFs or use 'fixed: true'")
        elif element.fixed is False and not element.adjust:
            problems.append(f"{where}, field 'fixed': 'fixed: false' needs the adjustable DOFs ('adjust')")
        for name, dof in (element.adjust or {}).items():
            if name in type(element).shape_dofs:
                why = element.check_shape_range(name, *dof.range)
                if why:
                    problems.append(f"{where}, field 'adjust.{name}.range': {list(dof.range)}: {why}")
                continue
            limit, unit = (MAX_TILT_RANGE, "degrees") if name.startswith("tilt") else (MAX_TRANSLATION_RANGE, "mm")
            if max(abs(v) for v in dof.range) > limit:
                problems.append(
                    f"{where}, field 'adjust.{name}.range': {list(dof.range)} is beyond any motor's travel "
                    f"(at most +-{limit:g} {unit})"
                )
        problems += _orientation_problems(where, element)
        if getattr(element, "type", None) == "slit" and element.slope_error is not None:
            problems.append(f"{where}, field 'slope_error': a slit has no surface to carry a height error")
        if element.motion is not None and not element.adjust:
            problems.append(f"{where}, field 'motion': a motion model needs adjustable DOFs ('adjust')")
    problems += _orientation_problems(f"{path}: detector", spec.detector)
    if problems:
        raise BeamlineError("\n".join(problems))


def _orientation_problems(where: str, element) -> list[str]:
    """An orientation taken from the beam (``grazing``, ``square_to_beam``) replaces the pose's tilts."""
    grazing, square = getattr(element, "grazing", None), element.square_to_beam
    given = [name for name, value in (("grazing", grazing), ("square_to_beam", square)) if value is not None]
    if not given:
        return []
    problems = []
    if len(given) == 2:
        problems.append(f"{where}, field 'square_to_beam': give 'grazing' or 'square_to_beam', not both")
    tilts = [f for f in ("tilt_x", "tilt_y", "tilt_z") if getattr(element.pose, f) != 0]
    if tilts:
        problems.append(
            f"{where}, field 'pose.{tilts[0]}': the tilts come from the beam ('{given[0]}'); leave the pose's "
            "tilts at 0 (adjust them as DOFs instead)"
        )
    if grazing is not None and getattr(element, "type", None) == "slit":
        problems.append(f"{where}, field 'grazing': a slit reflects nothing; use square_to_beam")
    if grazing is not None and getattr(element, "facing", "+z") != "+z":
        problems.append(f"{where}, field 'facing': a mirror oriented by 'grazing' faces the beam with its +z side")
    return problems


def parse_beamline(raw: Any, path: str = "<beamline>") -> BeamlineSpec:
    """Validate already-parsed YAML data; raise :class:`BeamlineError` naming ``path``."""
    if not isinstance(raw, dict):
        raise BeamlineError(f"{path}: top level, field 'name': the file must hold a mapping, got {type(raw).__name__}")
    try:
        spec = BeamlineSpec.model_validate(raw)
    except ValidationError as error:
        raise BeamlineError(_format_errors(path, raw, error)) from None
    _check_cross_fields(path, spec)
    return spec


if TYPE_CHECKING:
    _BaseLoader = yaml.SafeLoader
else:
    _BaseLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # the C loader where libyaml is there


class _UniqueKeyLoader(_BaseLoader):  # type: ignore[misc,valid-type]
    """A safe YAML loader that refuses duplicate keys (YAML would silently keep the last one)."""


def _unique_mapping(loader, node, deep=False):
    keys = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in keys:
            mark = key_node.start_mark
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r} (line {mark.line + 1}): each field may appear once", mark
            )
        keys.add(key)
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _unique_mapping)


def _shape(value, memo: dict, active: set) -> tuple[int, int]:
    """(nodes, depth) of ``value`` as a traversal would see it, with YAML aliases expanded, in time linear in
    the *unexpanded* document: a shared node (an alias) is measured once. A self-referencing one raises."""
    key = id(value)
    if key in memo:
        return memo[key]
    if not isinstance(value, dict | list):
        return 1, 0
    if key in active:
        raise ValueError("a node that contains itself (a recursive alias)")
    active.add(key)
    children = value.values() if isinstance(value, dict) else value
    nodes, depth = 1, 0
    for child in children:
        n, d = _shape(child, memo, active)
        nodes, depth = nodes + n, max(depth, d + 1)
        if nodes > MAX_NODES or depth > MAX_NESTING:
            break  # already too big: the caller refuses it
    active.discard(key)
    memo[key] = (nodes, depth)
    return nodes, depth


def read_yaml(path: str | Path, what: str = "beamline file") -> tuple[object, bytes]:
    """Read a YAML file the project takes from a user, bounded: the data and the file's bytes.

    Only a regular file of at most ``MAX_FILE_BYTES`` is read (a FIFO or a device must not hang the
    program), with a safe loader that refuses duplicate keys; a document nested more than ``MAX_NESTING``
    deep, or of more than ``MAX_NODES`` values once its aliases are expanded (an alias bomb), or one that
    contains itself, is refused before anything traverses it. Errors name the file (:class:`BeamlineError`).
    """
    path = Path(path)
    try:
        if not path.exists():
            raise BeamlineError(f"{path}: cannot read the {what} (no such file)")
        if not path.is_file():
            raise BeamlineError(f"{path}: not a regular file (a {what} must be a YAML file)")
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise BeamlineError(f"{path}: {size} bytes is too large for a {what} (at most {MAX_FILE_BYTES})")
        with open(path, "rb") as handle:
            data = handle.read(MAX_FILE_BYTES + 1)
    except OSError as error:
        raise BeamlineError(f"{path}: cannot read the {what} ({error.strerror})") from None
    if len(data) > MAX_FILE_BYTES:
        raise BeamlineError(f"{path}: too large for a {what} (at most {MAX_FILE_BYTES} bytes)")
    try:
        raw = yaml.load(data, Loader=_UniqueKeyLoader)  # noqa: S506 (a safe loader, with duplicate keys refused)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise BeamlineError(f"{path}: not valid YAML{at}: {getattr(error, 'problem', error)}") from None
    except RecursionError:
        raise BeamlineError(f"{path}: nested too deeply to be a {what}") from None
    try:
        nodes, depth = _shape(raw, {}, set())
    except ValueError as error:
        raise BeamlineError(f"{path}: {error}: not a {what}") from None
    if depth > MAX_NESTING:
        raise BeamlineError(f"{path}: nested more than {MAX_NESTING} levels deep: not a {what}")
    if nodes > MAX_NODES:
        raise BeamlineError(
            f"{path}: more than {MAX_NODES} values once its aliases are expanded: not a {what} (a YAML alias bomb?)"
        )
    return raw, data


def read_beamline(path: str | Path) -> tuple[BeamlineSpec, bytes]:
    """Read and validate a beamline file (bounded, :func:`read_yaml`); return the spec and the file's bytes."""
    raw, data = read_yaml(path)
    return parse_beamline(raw, str(path)), data
