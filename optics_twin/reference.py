"""Measured or simulated (params, state) samples, such as the paper's Zemax data, mapped onto a beamline.

A dataset is an ``.npz`` file with ``params`` (n, D) and ``state`` (n, 4) float arrays. Its params are
either *offsets* from nominal in the beamline's DOF order (system1's convention) or *absolute*
placements, six numbers x, y, z (mm), tilt-x, tilt-y, tilt-z (degrees) per adjustable element in
element order (system2's convention, Zemax's object placement); absolute params map to DOF offsets by
subtracting the beamline's nominal pose numbers, which requires every element in the data to adjust
all six. A row whose state is all zeros, or has a zero semi-axis, is a configuration where no spot
was measured: it is returned as beam lost (``valid`` False), never as a spot of size zero.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from optics_twin.beamline import Beamline
from optics_twin.errors import DataError
from optics_twin.npz import load_arrays

CONVENTIONS = ("offsets", "absolute")
MIN_SAMPLES = 10


def nominal_dof_values(beamline: Beamline) -> np.ndarray:
    """The absolute placement (mm or degrees) at which each adjustable DOF's offset is zero, (D,).

    That is the nominal pose number behind the DOF, unless the file is a calibrated one: calibration
    moves the nominal poses to where the optics really are, while the motors still read the positions
    they read before, so its ``calibration.motor_zero`` keeps the original zeros.
    """
    motor_zero = (beamline.spec.calibration or {}).get("motor_zero")
    if isinstance(motor_zero, dict) and all(d.name in motor_zero for d in beamline.dofs):
        for d in beamline.dofs:
            value = motor_zero[d.name]
            if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
                raise DataError(
                    f"{beamline.path}: calibration.motor_zero.{d.name}: {value!r} is not a finite number ({d.unit})"
                )
        return np.array([float(motor_zero[d.name]) for d in beamline.dofs])
    return np.array([d.nominal for d in beamline.dofs])


def load_dataset(path: str | Path, beamline: Beamline, convention: str = "offsets"):
    """Read a dataset and return ``(dofs (n, D) offsets from nominal, states (n, 4) mm, valid (n,))``."""
    if convention not in CONVENTIONS:
        raise DataError(f"{path}: unknown params convention {convention!r}; expected one of {CONVENTIONS}")
    arrays = load_arrays(path, ("params", "state"))  # headers checked before anything is loaded
    params, states = np.asarray(arrays["params"], float), np.asarray(arrays["state"], float)
    if not (np.isfinite(params).all() and np.isfinite(states).all()):
        raise DataError(f"{path}: params or state holds NaN or inf")
    n_dofs = len(beamline.dofs)
    if params.ndim != 2 or params.shape[1] != n_dofs or states.shape != (params.shape[0], 4):
        raise DataError(
            f"{path}: params {params.shape} and state {states.shape} do not fit {beamline.path} "
            f"({n_dofs} DOFs: params must be (n, {n_dofs}) and state (n, 4))"
        )
    dofs = params - nominal_dof_values(beamline) if convention == "absolute" else params
    valid = ~((states == 0).all(axis=1) | (states[:, 2] <= 0) | (states[:, 3] <= 0))
    return dofs, states, valid


@dataclass
class Dataset:
    """Samples mapped onto a beamline's DOFs: offsets (n, D) mm/deg, states (n, 4) mm, beam-arrived (n,)."""

    path: str
    sha256: str
    convention: str
    dofs: np.ndarray
    states: np.ndarray
    valid: np.ndarray


def _inside_fraction(values: np.ndarray, low: np.ndarray, high: np.ndarray) -> float:
    margin = 0.05 * (high - low)
    return float(((values >= low - margin) & (values <= high + margin)).mean())


def read_dataset(path: str | Path, beamline: Beamline, convention: str = "auto") -> Dataset:
    """Read ``path`` for ``beamline``, checked; ``convention`` is ``offsets``, ``absolute`` or ``auto``.

    ``auto`` decides from the numbers whether the params are DOF offsets (inside the DOF ranges) or
    absolute placements (inside the ranges around the nominal pose numbers). Rows with a NaN or inf
    are an error, not something to skip silently.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: no such dataset file")
    low, high = beamline.dof_bounds
    if convention == "auto":
        raw_dofs, _, _ = load_dataset(path, beamline, "offsets")
        as_offsets = _inside_fraction(raw_dofs, low, high)
        as_absolute = _inside_fraction(raw_dofs - nominal_dof_values(beamline), low, high)
        if max(as_offsets, as_absolute) < 0.95:
            raise DataError(
                f"{path}: its params fit neither convention for {beamline.path} (only {100 * as_offsets:.0f} % "
                f"inside the DOF ranges as offsets, {100 * as_absolute:.0f} % as absolute placements): "
                "is it a dataset of this beamline?"
            )
        convention = "offsets" if as_offsets >= as_absolute else "absolute"
    dofs, states, valid = load_dataset(path, beamline, convention)
    bad = ~(np.isfinite(dofs).all(1) & np.isfinite(states).all(1))
    if bad.any():
        rows = np.flatnonzero(bad)
        raise DataError(f"{path}: {bad.sum()} rows hold NaN or inf (rows {', '.join(map(str, rows[:5]))}...)")
    if valid.sum() < MIN_SAMPLES:
        raise DataError(f"{path}: {valid.sum()} samples with a spot; calibration needs at least {MIN_SAMPLES}")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    return Dataset(str(path), digest, convention, dofs, states, valid)
