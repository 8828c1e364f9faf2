"""Calibrate the twin to measurements: fit the beamline's real geometry through the differentiable tracer.

    python -m optics_twin.calibrate fit beamlines/system1.yaml --data data/reference/system1_zemax.npz \\
        --out beamlines/system1_calibrated.yaml
    python -m optics_twin.calibrate report beamlines/system1_calibrated.yaml \\
        --data data/reference/system1_zemax.npz

A drawing is not the as-built beamline: poses are off, radii are off, the source points elsewhere,
and motors do not move the optics exactly along the axes they are named after. Calibration takes a
few hundred measured (motor settings, spot state) samples and fits those numbers (see
:mod:`optics_twin.calibrate.model` for what is fitted, :mod:`optics_twin.calibrate.fit` for how),
then writes an ordinary beamline file with the fitted numbers in it and a ``calibration`` block that
says what was done and how well the result predicts samples it never saw.

Units: lengths mm, angles degrees, as everywhere in the beamline files.
"""

from __future__ import annotations

import datetime
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from optics_twin.beamline import Beamline, load
from optics_twin.calibrate.data import split
from optics_twin.calibrate.errors import error_summary, format_summary
from optics_twin.calibrate.fit import FitResult, FitSettings, fit_model
from optics_twin.calibrate.model import GROUPS, CalibrationModel, PriorWidths
from optics_twin.calibrate.size_readout import fit_size_readout, provenance, without_slopes, write_size_readout
from optics_twin.calibrate.writer import write_beamline
from optics_twin.reference import Dataset, nominal_dof_values, read_dataset
from optics_twin.schema import BeamlineError, parse_beamline

__all__ = ["CalibrationModel", "FitSettings", "GROUPS", "PriorWidths", "calibrate", "predict", "read_dataset"]


@dataclass
class Calibration:
    """What :func:`calibrate` returns: the fitted model and numbers, the new beamline, and its report."""

    model: CalibrationModel
    fit: FitResult
    raw: dict  # the calibrated beamline as YAML-ready data
    beamline: Beamline  # ... built, as it will trace from the file
    report: dict
    train: np.ndarray
    held_out: np.ndarray


def predict(beamline: Beamline, dofs: np.ndarray, n_rays: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """States and beam-arrived flags of a beamline for DOF offsets (mm, degrees), without gradients."""
    with torch.no_grad():
        return beamline.state(np.asarray(dofs, float), n_rays=n_rays)


def calibrate(
    beamline: Beamline,
    data: Dataset,
    *,
    groups: tuple[str, ...] = GROUPS,
    holdout: float = 0.1,
    max_samples: int | None = None,
    seed: int = 0,
    n_rays: int | None = 512,
    settings: FitSettings | None = None,
    widths: PriorWidths | None = None,
    show_progress: bool = True,
    command: str = "",
    size_readout: bool = True,
    only: tuple[str, ...] | None = None,
    rows: tuple[int, int] | None = None,
) -> Calibration:
    """Fit ``beamline`` to ``data``; score the result on the held-out samples (the file's own ray count).

    With ``size_readout`` (the default) the semi-axes' residual after the geometry fit is fitted as a
    linear function of the DOFs and written into ``detector.readout`` (see
    :mod:`optics_twin.calibrate.size_readout`); the report gives the held-out error with and without it.
    ``only``: patterns naming which of the groups' numbers to fit (:class:`CalibrationModel`). ``rows``:
    ``(start, stop)``, fit and judge only those rows of the data file (one batch of measurements).
    """
    settings = settings or FitSettings(seed=seed)
    train, held = split(len(data.dofs), holdout, seed, max_samples, rows)
    fit_rows = train[data.valid[train]]
    model = CalibrationModel(
        beamline, groups, widths or PriorWidths(), n_rays=min(n_rays or beamline.n_rays, beamline.n_rays), only=only
    )
    result = fit_model(model, data.dofs[fit_rows], data.states[fit_rows], settings, show_progress)
    raw = model.to_spec_dict(result.theta)
    calibrated = Beamline(parse_beamline(raw, "<calibrated>"), "<calibrated>")
    geometry_only = calibrated
    readout_fit = None
    if size_readout:
        readout_fit = fit_size_readout(calibrated, data.dofs[fit_rows], data.states[fit_rows], data.valid[fit_rows])
        raw = write_size_readout(raw, calibrated, readout_fit)
        calibrated = Beamline(parse_beamline(raw, "<calibrated>"), "<calibrated>")
    report = {
        "train": error_summary(*predict(calibrated, data.dofs[train]), data.states[train], data.valid[train]),
        "held_out": (
            error_summary(*predict(calibrated, data.dofs[held]), data.states[held], data.valid[held])
            if len(held)
            else None
        ),
        "drawing_held_out": (
            error_summary(*predict(beamline, data.dofs[held]), data.states[held], data.valid[held])
            if len(held)
            else None
        ),
        "geometry_only_held_out": (
            error_summary(*predict(geometry_only, data.dofs[held]), data.states[held], data.valid[held])
            if len(held) and readout_fit is not None
            else None
        ),
    }
    physical = model.physical(result.theta)
    assert result.posterior_std is not None  # fit_model always estimates it
    not_determined = [p.name for p, s in zip(model.parameters, result.posterior_std, strict=True) if s > 0.5]
    raw["calibration"] = {
        "from": {"file": beamline.path, "physics_sha256": beamline.sha256},
        "data": {"file": data.path, "sha256": data.sha256, "convention": data.convention},
        "split": {
            "holdout": holdout,
            "seed": seed,
            "max_samples": max_samples,
            **({"rows": [int(rows[0]), int(rows[1])]} if rows is not None else {}),
            "train_samples": int(len(train)),
            "fitted_samples": int(len(fit_rows)),
            "held_out_samples": int(len(held)),
        },
        "fitted": {"groups": list(groups), "parameters": model.size, "rays": model.n_rays},
        "settings": asdict(settings),
        "prior_widths": asdict(model.widths),
        "held_out": _rounded(report["held_out"]),
        "drawing_held_out": _rounded(report["drawing_held_out"]),
        "train": _rounded(report["train"]),
        "size_readout": (
            provenance(readout_fit, _rounded(report["geometry_only_held_out"])) if readout_fit is not None else None
        ),
        "not_determined_by_data": not_determined,
        "largest_changes": {
            name: {"drawing": round(d, 6), "fitted": round(f, 6), "unit": u}
            for name, (d, f, u) in sorted(
                physical.items(),
                key=lambda kv: -abs(result.theta[model.names.index(kv[0])]),
            )[:12]
        },
        "date": datetime.date.today().isoformat(),
        "command": command,
    }
    if data.convention == "absolute":  # motors keep reading what they read at the drawing's nominal
        raw["calibration"]["motor_zero"] = dict(
            zip(beamline.dof_names, map(float, nominal_dof_values(beamline)), strict=True)
        )
    calibrated = Beamline(parse_beamline(raw, "<calibrated>"), "<calibrated>")
    return Calibration(model, result, raw, calibrated, report, train, held)


def training_rows(beamline: Beamline, data: Dataset) -> tuple[np.ndarray, np.ndarray]:
    """The (training, held-out) rows of ``data`` that ``beamline``'s calibration used (raises
    :class:`BeamlineError` for a file that was not calibrated on this dataset)."""
    c = beamline.spec.calibration or {}
    if c.get("data", {}).get("sha256") != data.sha256 or "split" not in c:
        raise BeamlineError(
            f"{beamline.path}: not calibrated on {data.path} (its calibration block names another data file "
            "or none), so which samples it was fitted on is unknown"
        )
    holdout, seed, max_samples, rows = calibration_split(beamline)
    if rows is not None and rows[1] > len(data.dofs):
        raise BeamlineError(
            f"{beamline.path}: calibration.split.rows {list(rows)}: {data.path} has only {len(data.dofs)} rows"
        )
    return split(len(data.dofs), holdout, seed, max_samples, rows)


def calibration_split(beamline: Beamline) -> tuple[float, int, int | None, tuple[int, int] | None]:
    """``(holdout, seed, max_samples, rows)`` of the split a calibrated file records, each checked (the file
    may have been edited by hand): a wrong one is a :class:`BeamlineError` naming the field. ``rows`` is
    ``None`` where the file was fitted on every row."""
    s = (beamline.spec.calibration or {}).get("split")
    where = f"{beamline.path}: calibration.split"
    if not isinstance(s, dict):
        raise BeamlineError(f"{where}: expected a mapping with holdout, seed and max_samples")
    holdout, seed, max_samples = s.get("holdout"), s.get("seed"), s.get("max_samples")
    if isinstance(holdout, bool) or not isinstance(holdout, int | float) or not 0.0 <= holdout < 1.0:
        raise BeamlineError(f"{where}.holdout: {holdout!r} is not a fraction in [0, 1)")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise BeamlineError(f"{where}.seed: {seed!r} is not a non-negative integer")
    if max_samples is not None and (
        isinstance(max_samples, bool) or not isinstance(max_samples, int) or max_samples < 1
    ):
        raise BeamlineError(f"{where}.max_samples: {max_samples!r} is not a positive integer")
    rows = s.get("rows")
    if rows is not None:
        if (
            not isinstance(rows, list)
            or len(rows) != 2
            or not all(isinstance(r, int) and not isinstance(r, bool) for r in rows)
            or not 0 <= rows[0] < rows[1]
        ):
            raise BeamlineError(f"{where}.rows: {rows!r} is not [start, stop] with 0 <= start < stop")
        rows = (rows[0], rows[1])
    return float(holdout), seed, max_samples, rows


def refit_size_readout(beamline: Beamline, data: Dataset, command: str = "") -> tuple[dict, dict]:
    """A calibrated beamline with its size readout (re)fitted on the samples its calibration was fitted
    on, the geometry unchanged: the YAML-ready spec and a report (held-out errors before and after)."""
    train, held = training_rows(beamline, data)
    fit_rows = train[data.valid[train]]
    fit = fit_size_readout(beamline, data.dofs[fit_rows], data.states[fit_rows], data.valid[fit_rows])
    raw = beamline.spec.model_dump(mode="json", exclude_none=True, warnings=False)
    raw = write_size_readout(raw, beamline, fit)
    refitted = Beamline(parse_beamline(raw, "<calibrated>"), "<calibrated>")
    geometry = without_slopes(beamline)
    report = {
        "held_out": error_summary(*predict(refitted, data.dofs[held]), data.states[held], data.valid[held])
        if len(held)
        else None,
        "geometry_only_held_out": error_summary(
            *predict(geometry, data.dofs[held]), data.states[held], data.valid[held]
        )
        if len(held)
        else None,
    }
    c = raw["calibration"]
    c["size_readout"] = {
        **provenance(fit, _rounded(report["geometry_only_held_out"])),
        "command": command,
        "date": datetime.date.today().isoformat(),
    }
    if report["held_out"] is not None:
        c["held_out"] = _rounded(report["held_out"])
    return raw, report


def _rounded(summary: dict | None):
    if summary is None:
        return None

    def r(v):
        if isinstance(v, dict):
            return {k: r(x) for k, x in v.items()}
        return round(v, 6) if isinstance(v, float) else v

    return r(summary)


def header(raw: dict) -> str:
    """The comment at the top of a calibrated file, from its spec's ``calibration`` block."""
    c = raw["calibration"]
    held, source, data, split = c.get("held_out"), c.get("from"), c.get("data", {}), c.get("split", {})
    lines = []
    if "date" in c:  # a block written by fit; one written by another tool (benchmarks.levers_layout) has less
        lines.append(f"{raw['name']}: calibrated by optics_twin.calibrate on {c['date']}")
    if source:
        lines.append(f"from {source['file']} (physics sha256 {source['physics_sha256'][:12]})")
    if data:
        ending = "," if "fitted" in c else "."
        lines.append(f"to {data['file']} (sha256 {data['sha256'][:12]}, {data['convention']} params){ending}")
    if "fitted" in c:
        fitted = (
            f"{split.get('fitted_samples', '?')} samples fitted; fitted: {', '.join(c['fitted']['groups'])} "
            f"({c['fitted']['parameters']} numbers)."
        )
        if split.get("rows"):
            start, stop = split["rows"]
            fitted = f"rows {start}-{stop - 1} of the data file only (one batch of measurements): " + fitted
        lines.append(fitted)
    size = c.get("size_readout")
    if held:
        geometry = (size or {}).get("geometry_only_held_out")
        drawing = c.get("drawing_held_out")
        lines.append(
            f"Held-out ({held['scored']} samples): mean WMAE {held['wmae_mean']:.4f} mm"
            + (f" ({geometry['wmae_mean']:.4f} without the size readout's dof_slopes)" if geometry else "")
            + (f"; the drawing: {drawing['wmae_mean']:.4f} mm." if drawing else ".")
        )
    if size:
        lines.append("detector.readout.dof_slopes is an empirical size correction fitted to the data, not geometry.")
    if c.get("apertures"):
        lines.append(
            "The mirrors' clear apertures and the sensor's size are fitted to where the data lost the beam "
            "(calibration.apertures holds the drawing's)."
        )
    lost = c.get("lost_threshold")
    if lost:
        lines.append(
            f"detector.min_arrived_fraction {lost['min_arrived_fraction']} is fitted: below it the camera reports the "
            f"beam lost (held out: {lost['held_out']['caught']} of the data's losses caught, "
            f"{lost['held_out']['false']} of its spots called lost)."
        )
    lines.append("Units: lengths mm, angles degrees. See docs/calibration.md; the 'calibration' block is provenance.")
    return "\n".join(lines)


def save(calibration: Calibration | dict, path: str | Path) -> None:
    """Write a calibrated beamline file (validated: it must read back as a beamline); ``calibration`` is a
    :class:`Calibration` or a YAML-ready spec with a ``calibration`` block."""
    raw = calibration.raw if isinstance(calibration, Calibration) else calibration
    write_beamline(path, raw, header(raw))


def describe(calibration: Calibration) -> str:
    """A printed report: errors before and after, what changed most, what the data does not determine."""
    lines = []
    report = calibration.report
    if report["held_out"]:
        lines.append(format_summary("drawing, held out   ", report["drawing_held_out"]))
        if report.get("geometry_only_held_out"):
            lines.append(format_summary("geometry, held out  ", report["geometry_only_held_out"]))
        lines.append(format_summary("calibrated, held out", report["held_out"]))
    lines.append(format_summary("calibrated, training", report["train"]))
    c = calibration.raw["calibration"]
    lines.append("largest changes (drawing -> fitted):")
    for name, change in c["largest_changes"].items():
        lines.append(f"  {name:32s} {change['drawing']:+12.5f} -> {change['fitted']:+12.5f} {change['unit']}")
    nd = c["not_determined_by_data"]
    lines.append(
        f"{len(nd)} of {calibration.model.size} numbers are not determined by the data (posterior width > half the "
        f"prior's; they stay near the drawing): {', '.join(nd[:20])}{' ...' if len(nd) > 20 else ''}"
    )
    return "\n".join(lines)


__all__ += ["Calibration", "describe", "header", "load", "refit_size_readout", "save", "training_rows"]
