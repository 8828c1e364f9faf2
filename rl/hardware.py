"""What the alignment plan asks of a beamline's devices: axes that move, and a spot it can read.

The plan (:func:`rl.plans.align`) talks to devices only through Bluesky messages, so any ophyd or
ophyd-async device works, the twin's simulated ones (:mod:`optics_twin.devices`) being one
implementation of this contract:

* **An axis per DOF** (:class:`Axis`): anything ``bps.mv`` can move and ``bps.rd`` can read (an
  ``EpicsMotor``, an ``ophyd.sim.SynAxis``, the twin's ``TwinMotor``), with its ``unit`` (a length: nm,
  um, mm, ...; an angle: urad, mrad, deg, ...), its ``zero`` (the device's position, in its unit, where
  the DOF is at the beamline file's nominal) and its ``sign`` (-1 where the device counts the other
  way). :func:`axes_for` builds them for a beamline, with ``absolute=True`` for motors that read
  absolute positions: the zeros are then the file's nominal numbers, or a calibrated file's
  ``calibration.motor_zero`` (the positions the motors read at the drawing's nominal), in the device's unit.
* **A spot** (:class:`FieldSpot`): the fields of a detector's ``read()`` that hold the centre and the
  semi-axes (``cx``, ``cy``, ``a``, ``b``: 2-sigma half-widths, in ``unit``), and optionally whether
  there is a beam, whether the frame saturated, and its peak as a fraction of full scale. A field is
  named by its key in the reading (``"cam_stats_centroid_x"``) or by the part after the detector's
  name (``"cx"`` for ``camera_cx``). Or (:class:`ImageSpot`) an image signal (an areaDetector's
  ``image.array_data``, flat or 2-D) fitted by the project's ISO 11146 spot fit on the sensor's grid.
* **Optionally an exposure** (:class:`AutoExposure`): a settable exposure time the plan halves on a
  saturated frame and doubles on a dim one, within limits, before it trusts the frame.

Units: DOF offsets in mm and degrees (the beamline file's); device positions in the axis's unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from optics_twin.errors import UsageError
from optics_twin.units import ANGLE_UNITS, LENGTH_UNITS

QUANTITIES = ("cx", "cy", "a", "b")


def _unit_table(dof_unit: str) -> dict[str, float]:
    return LENGTH_UNITS if dof_unit == "mm" else ANGLE_UNITS


@dataclass(frozen=True)
class Axis:
    """One DOF driven by one settable device: device position = ``zero + sign * offset`` (in ``unit``).

    ``unit``: the device's unit (None: the DOF's own, mm or deg); ``zero``: the device's position (its
    unit) at the DOF's nominal; ``sign``: +1, or -1 for a device that counts the other way.
    """

    device: Any
    unit: str | None = None
    zero: float = 0.0
    sign: float = 1.0

    def factor(self, dof) -> float:
        """Device units per DOF unit (a DOF in degrees on a urad motor: 17453.3)."""
        if self.unit is None or self.unit == dof.unit:
            return 1.0
        table = _unit_table(dof.unit)
        if self.unit not in table:
            kind = "length" if dof.unit == "mm" else "angle"
            raise UsageError(
                f"axis {dof.name}: unit {self.unit!r} is not a unit of {kind} (the DOF is in {dof.unit}); "
                f"use one of {', '.join(table)}"
            )
        return table[dof.unit] / table[self.unit]

    def to_device(self, dof, offset: float) -> float:
        """The device position (its unit) that puts the DOF at ``offset`` (mm or degrees from nominal)."""
        return float(self.zero + self.sign * self.factor(dof) * offset)

    def to_offset(self, dof, position: float) -> float:
        """The DOF offset (mm or degrees from nominal) of the device at ``position`` (its unit)."""
        return float((position - self.zero) / (self.sign * self.factor(dof)))


def as_axes(beamline, motors: dict) -> dict[str, Axis]:
    """``motors`` (DOF name -> :class:`Axis` or a bare device in the DOF's unit, zero at nominal) in the
    beamline's DOF order; a missing, extra or misordered name is a :class:`UsageError` that lists them."""
    names = beamline.dof_names
    if list(motors) != names:
        missing = [n for n in names if n not in motors]
        extra = [n for n in motors if n not in names]
        detail = (f"missing {missing}; " if missing else "") + (f"not DOFs of the file {extra}; " if extra else "")
        raise UsageError(f"motors must be the beamline's DOFs in order: {names} ({detail or 'misordered'})")
    axes = {n: m if isinstance(m, Axis) else Axis(m) for n, m in motors.items()}
    for dof in beamline.dofs:
        axis = axes[dof.name]
        axis.factor(dof)  # a unit of the wrong kind fails here, before anything moves
        if axis.sign not in (1, -1, 1.0, -1.0) or not math.isfinite(axis.zero):
            raise UsageError(f"axis {dof.name}: sign must be +1 or -1 and zero a finite number")
    return axes


def axes_for(
    beamline, devices: dict, units: dict | str | None = None, *, absolute: bool = False, signs: dict | None = None
) -> dict[str, Axis]:
    """Axes for ``beamline``'s DOFs from ``devices`` (DOF name -> device).

    ``units``: one unit for every device of a kind it fits (``"urad"`` is applied to the angle DOFs
    only), or DOF name -> unit; None: the DOFs' own units. ``absolute``: the devices read absolute
    positions, so each zero is the DOF's nominal number (a calibrated file's ``calibration.motor_zero``
    where it has one), converted to the device's unit; otherwise zero is 0 (devices read offsets).
    ``signs``: DOF name -> -1 for devices counting the other way.
    """
    from optics_twin.reference import nominal_dof_values

    as_axes(beamline, devices)  # names checked first: a missing one is listed
    zeros = nominal_dof_values(beamline) if absolute else np.zeros(len(beamline.dofs))
    axes = {}
    for dof, zero in zip(beamline.dofs, zeros, strict=True):
        if isinstance(units, dict):
            unit = units.get(dof.name)
        else:  # one unit for the DOFs of its kind, or each DOF's own
            unit = units if isinstance(units, str) and units in _unit_table(dof.unit) else None
        factor = Axis(None, unit).factor(dof)
        axes[dof.name] = Axis(devices[dof.name], unit, float(zero) * factor, float((signs or {}).get(dof.name, 1.0)))
    return as_axes(beamline, axes)


@dataclass
class SpotReading:
    """One frame's spot: ``state`` [cx, cy, a, b] mm, whether there was a beam, and how trustworthy it is
    (``saturated``; ``peak``: the brightest pixel above background as a fraction of full scale, NaN unknown)."""

    state: np.ndarray
    beam: bool
    saturated: bool = False
    peak: float = math.nan


def _key(reading: dict, detector, name: str) -> str | None:
    if name in reading:
        return name
    prefixed = f"{getattr(detector, 'name', '')}_{name}"
    return prefixed if prefixed in reading else None


@dataclass
class FieldSpot:
    """The spot from named fields of ``detector.read()`` (see the module docstring).

    ``fields``: quantity -> field for cx, cy, a, b (in ``unit``, a length unit); ``widths``: what the a and
    b fields hold, "2sigma" (the paper's semi-axes) or "sigma" (an areaDetector Stats plugin's sigma,
    doubled here); ``beam``, ``saturated``, ``peak``: optional fields (None or absent from the reading: a
    beam is assumed where all four are finite, saturation and peak unknown).
    """

    detector: Any
    fields: dict = field(default_factory=lambda: {q: q for q in QUANTITIES})
    unit: str = "mm"
    widths: str = "2sigma"
    beam: str | None = "beam"
    saturated: str | None = "saturated"
    peak: str | None = "peak"

    def __post_init__(self):
        if self.unit not in LENGTH_UNITS:
            raise UsageError(f"spot unit {self.unit!r} is not a length unit: use one of {', '.join(LENGTH_UNITS)}")
        if self.widths not in ("2sigma", "sigma"):
            raise UsageError(f"spot widths {self.widths!r}: use '2sigma' (semi-axes) or 'sigma'")
        if set(self.fields) != set(QUANTITIES):
            raise UsageError(f"spot fields must name each of {QUANTITIES}, got {sorted(self.fields)}")

    def parse(self, reading: dict) -> SpotReading:
        """The spot in a reading (key -> {"value": ...}); a field the reading lacks is a UsageError naming it."""
        values = []
        for quantity in QUANTITIES:
            key = _key(reading, self.detector, self.fields[quantity])
            if key is None:
                raise UsageError(
                    f"the reading of {getattr(self.detector, 'name', self.detector)!r} has no field "
                    f"{self.fields[quantity]!r} for {quantity} (it has {sorted(reading)}); "
                    "name it in FieldSpot(fields=...)"
                )
            values.append(float(reading[key]["value"]))
        state = np.array(values) * LENGTH_UNITS[self.unit] * ([1, 1, 2, 2] if self.widths == "sigma" else 1)
        optional = {}
        for name in ("beam", "saturated", "peak"):
            label = getattr(self, name)
            key = _key(reading, self.detector, label) if label else None
            optional[name] = reading[key]["value"] if key else None
        beam = bool(np.isfinite(state).all()) and (optional["beam"] is None or bool(optional["beam"]))
        return SpotReading(
            state if beam else np.zeros(4),
            beam,
            bool(optional["saturated"]) if optional["saturated"] is not None else False,
            float(optional["peak"]) if optional["peak"] is not None else math.nan,
        )

    def read(self):
        """(plan) The spot of the detector's current reading; None where no device answers (a dry run)."""
        from bluesky import plan_stubs as bps

        reading = yield from bps.read(self.detector)
        return None if reading is None else self.parse(reading)


@dataclass
class ImageSpot:
    """The spot fitted from a camera image (:func:`optics_twin.camera.fit_spot`, ISO 11146).

    ``image``: the signal holding the frame (2-D, or flat with ``shape`` (rows, columns)); ``grid``: the
    sensor's :class:`~optics_twin.camera.Grid` (columns along the detector's local x, rows along y);
    ``min_signal``: counts above background below which there is no beam; ``saturation``: the ADC's full
    scale in counts.
    """

    detector: Any
    image: Any
    grid: Any
    min_signal: float
    saturation: float = 4095
    shape: tuple[int, int] | None = None

    def parse(self, frame) -> SpotReading:
        from optics_twin.camera import fit_spot

        frame = np.asarray(frame, float)
        shape = self.shape or (self.grid.ny, self.grid.nx)
        if frame.size != shape[0] * shape[1]:
            raise UsageError(f"the image has {frame.size} pixels; the grid is {shape[0]} x {shape[1]}")
        frame = frame.reshape(shape)
        fit = fit_spot(frame, self.grid, self.min_signal, saturation=self.saturation)
        return SpotReading(fit.state, fit.beam, fit.saturated, fit.peak)

    def read(self):
        from bluesky import plan_stubs as bps

        reading = yield from bps.read(self.detector)  # recorded in the event (the image itself is not)
        if reading is None:
            return None
        frame = yield from bps.rd(self.image, default_value=None)
        return None if frame is None else self.parse(frame)


@dataclass
class AutoExposure:
    """Bring a frame into range as an operator does: halve the exposure on a saturated frame, double it on
    a dim one (peak below ``dim`` of full scale, or no beam at the start), within [``low``, ``high``]
    (in ``unit``: "ms" or "s", an areaDetector's ``acquire_time``), at most ``max_changes`` times a frame."""

    signal: Any
    low: float = 0.01
    high: float = 1000.0
    unit: str = "ms"
    dim: float = 0.05
    max_changes: int = 10

    def __post_init__(self):
        if self.unit not in ("ms", "s"):
            raise UsageError(f"exposure unit {self.unit!r}: use 'ms' or 's'")
        if not (0 < self.low <= self.high) or not math.isfinite(self.high):
            raise UsageError(f"exposure limits [{self.low}, {self.high}] {self.unit}: need 0 < low <= high < inf")

    def next(self, current: float, spot: SpotReading, at_start: bool) -> tuple[float, str] | None:
        """The exposure to try next and why, or None where this frame is in range or the limits are reached."""
        if spot.saturated and current > self.low:
            return max(current / 2, self.low), "saturated"
        dim = spot.beam and math.isfinite(spot.peak) and spot.peak < self.dim
        if (dim or (at_start and not spot.beam)) and current < self.high and not spot.saturated:
            return min(current * 2, self.high), "dim" if spot.beam else "no beam"
        return None
