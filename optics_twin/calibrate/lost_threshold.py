"""When the camera reports "beam lost": the fraction of the beam its spot finder needs, fitted to measurements.

A twin says the beam is lost when fewer than ``detector.min_arrived_fraction`` of its rays reach the sensor
(0.05 by default: only a beam that is all but gone). A real spot finder gives up much earlier: of the
samples Zemax reports lost on the paper's system2, the calibrated twin has under 5 % of its rays on the
sensor for 14 % and under 80 % for 56 %, the rest of the beam cut off by a mirror's edge or the sensor's
(docs/calibration.md). This module fits that fraction on the samples a calibration was fitted on: the largest one at
which at most ``max_false`` of the samples where the data saw a spot would be called lost (calling more
samples lost only ever catches more of the data's losses, and false alarms too, so the cap decides it).
It is a readout number of the camera, written into ``detector.min_arrived_fraction``; the geometry is
not touched. Fractions are dimensionless, of the rays traced.
"""

from __future__ import annotations

import datetime
from dataclasses import dataclass

import numpy as np
import torch

from optics_twin.beamline import Beamline
from optics_twin.reference import Dataset
from optics_twin.schema import parse_beamline

GRID = np.round(np.arange(0.05, 0.96, 0.01), 2)  # candidate fractions of the beam


@dataclass
class LostThresholdFit:
    """The fitted fraction and, on the fitting rows and the held-out ones, how many of the data's lost
    samples it calls lost (``caught``) and how many of those with a spot (``false``), as fractions."""

    fraction: float
    max_false: float
    lost_fitted: int  # samples the data lost, among the fitted rows
    caught_fitted: float
    false_fitted: float
    lost_held_out: int
    caught_held_out: float
    false_held_out: float


def arrived_fraction(beamline: Beamline, dofs: np.ndarray, n_rays: int | None = None) -> np.ndarray:
    """Fraction (n,) of the traced rays that reach the sensor, per DOF vector (offsets in mm, degrees)."""
    with torch.no_grad():
        states, _ = beamline.state(np.asarray(dofs, float), n_rays=n_rays, flux=True)
    return np.asarray(states[:, 4], float)


def _rates(flux: np.ndarray, lost: np.ndarray, fraction: float) -> tuple[float, float]:
    said = flux < fraction
    caught = float(said[lost].mean()) if lost.any() else float("nan")
    false = float(said[~lost].mean()) if (~lost).any() else float("nan")
    return caught, false


def fit_lost_threshold(
    beamline: Beamline, data: Dataset, fitted: np.ndarray, held_out: np.ndarray, max_false: float = 0.02
) -> LostThresholdFit:
    """The largest fraction of :data:`GRID` that calls at most ``max_false`` of the ``fitted`` rows with a
    spot lost (the default 0.05 if none does), scored on both row sets."""
    if not 0.0 <= max_false < 1.0:
        raise ValueError(f"max_false {max_false} is not a fraction in [0, 1)")
    flux = arrived_fraction(beamline, data.dofs)
    lost = ~np.asarray(data.valid, bool)
    allowed = [f for f in GRID if _rates(flux[fitted], lost[fitted], f)[1] <= max_false]
    fraction = float(max(allowed)) if allowed else float(GRID[0])
    caught_f, false_f = _rates(flux[fitted], lost[fitted], fraction)
    caught_h, false_h = _rates(flux[held_out], lost[held_out], fraction) if len(held_out) else (np.nan, np.nan)
    return LostThresholdFit(
        fraction, max_false, int(lost[fitted].sum()), caught_f, false_f, int(lost[held_out].sum()), caught_h, false_h
    )


def with_lost_threshold(beamline: Beamline, fraction: float) -> Beamline:
    """The same beamline whose camera calls the beam lost below ``fraction`` of its rays."""
    raw = beamline.spec.model_dump(mode="json", exclude_none=True, warnings=False)
    raw["detector"]["min_arrived_fraction"] = float(fraction)
    return Beamline(parse_beamline(raw, beamline.path), beamline.path)


def write_lost_threshold(raw: dict, fit: LostThresholdFit, command: str = "") -> dict:
    """``raw`` (a calibrated beamline's YAML-ready spec) with the fitted fraction and its provenance."""
    raw["detector"]["min_arrived_fraction"] = fit.fraction

    def r(v):
        return None if v != v else round(float(v), 4)

    raw.setdefault("calibration", {})["lost_threshold"] = {
        "min_arrived_fraction": fit.fraction,
        "max_false": fit.max_false,
        "fitted": {"lost": fit.lost_fitted, "caught": r(fit.caught_fitted), "false": r(fit.false_fitted)},
        "held_out": {"lost": fit.lost_held_out, "caught": r(fit.caught_held_out), "false": r(fit.false_held_out)},
        "command": command,
        "date": datetime.date.today().isoformat(),
    }
    return raw
