"""How well each model of a beamline predicts measured samples it never saw, and how many it needs.

    python -m benchmarks.calibration_report beamlines/system1.yaml data/reference/system1_zemax.npz \
        --out results/calibration/system1
    python -m benchmarks.calibration_report beamlines/system2.yaml data/reference/system2_zemax.npz \
        --out results/calibration/system2 --calibrated beamlines/system2_calibrated.yaml

On the held-out split that ``python -m optics_twin.calibrate`` uses by default (10 %, seed 0), for
each number of training samples (the first N of the seeded training order): the drawing (nominal
twin), the twin calibrated on those N samples, the fitted polynomials of ``benchmarks.polynomial_fits``
(linear, quadratic with a ridge penalty, quadratic under a Huber loss at 0.01 mm) and the paper's MLP
architecture fitted to the same N samples (``optics_twin.surrogate.fit``); the calibrated twin is scored
with its empirical size readout and without it ("geometry only"). With ``--calibrated FILE`` the twin is
that calibrated file, not fitted again, and the others are fitted on the samples its calibration was
(its recorded split); with ``--rows START:STOP`` everything uses only those rows of the file (one
measurement batch: system2's file holds three, docs/experiments.md). The calibrated twin is also
scored with its camera's lost threshold fitted on the same samples (``optics_twin.calibrate.lost_threshold``)
and, with ``--apertures`` (``--shape ELEMENT=SHAPE`` as for ``calibrate apertures``), at the largest N with its
apertures fitted too (``optics_twin.calibrate.apertures``). With ``--levers`` (system1 only) each N also
fits the twin laid out from the samples' levers (``benchmarks.levers_layout``: chief-ray centres, no motion
matrix, no size slopes; its beam on up to 1000 of the N), and the same twin with an empirical size readout
fitted on the N too (``optics_twin.calibrate.size_readout``): what the slopes still buy on top of it.
Prints and writes ``table.md``/``table.csv`` (MAE per component, mean WMAE, fractions within 0.01/0.05/0.1
mm, how many of the samples the data lost the model says lost, and how many of those with a spot),
``data_efficiency.png`` (held-out WMAE against N) and ``command.txt``. Also estimates an upper bound of
the data's own noise from nearest-neighbour pairs (the part of their state difference a linear model does
not explain). Lengths mm.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch

import optics_twin
from benchmarks.levers_layout import DOFS as LEVERS_DOFS
from benchmarks.levers_layout import build, fit_layout
from benchmarks.polynomial_fits import linear_fit, quadratic_huber_fit, quadratic_ridge_fit
from optics_twin import cli
from optics_twin.beamline import Beamline
from optics_twin.calibrate import FitSettings, calibrate, predict, training_rows
from optics_twin.calibrate.apertures import fit_apertures, with_apertures
from optics_twin.calibrate.data import split
from optics_twin.calibrate.errors import error_summary
from optics_twin.calibrate.lost_threshold import fit_lost_threshold, with_lost_threshold
from optics_twin.calibrate.size_readout import fit_size_readout, without_slopes, write_size_readout
from optics_twin.errors import OpticsTwinError, UsageError, error_exit
from optics_twin.reference import read_dataset
from optics_twin.schema import parse_beamline
from optics_twin.surrogate import FitConfig, Surrogate
from optics_twin.surrogate import fit as fit_mlp

POLYNOMIALS = {"linear": linear_fit, "quadratic, ridge": quadratic_ridge_fit, "quadratic, Huber": quadratic_huber_fit}
LOST = "calibrated, lost threshold"
APERTURES = "calibrated, apertures"
MIN_LOST = 10  # the lost threshold is fitted only on rows holding at least this many of the data's losses
LEVERS, LEVERS_SLOPES = "levers twin", "levers twin + size slopes"
MODELS = ("calibrated twin", LOST, APERTURES, "calibrated, geometry only", *POLYNOMIALS, "MLP (paper)")
MODELS += (LEVERS, LEVERS_SLOPES)
LEVERS_SIZE_SAMPLES = 1000  # the beam's five numbers need no more (beamlines/system1_levers.yaml)


def mlp_fit(beamline, dofs, states, valid, seed):
    """The paper's MLP fitted to these samples only (its own 10 % of them picks the epoch to keep)."""
    config = FitConfig(holdout=0.0, seed=seed)
    checkpoint = fit_mlp(dofs, states, valid, beamline, config, {"kind": "benchmark"})
    model = Surrogate(checkpoint)
    return model.predict


def levers_twin(dofs: np.ndarray, states: np.ndarray) -> Beamline:
    """system1 laid out from the levers of these samples and fitted to them (``benchmarks.levers_layout``)."""
    states = np.where(np.isfinite(states), states, 0.0)  # lost samples: not whole spots, never fitted
    return build(fit_layout(dofs, states, LEVERS_SIZE_SAMPLES))


def noise_floor(dofs, states, valid, low, high) -> np.ndarray:
    """Upper bound of the per-component noise (mm): mean |(y_i - y_j) - L (x_i - x_j)| / sqrt(2) over
    nearest-neighbour pairs, L the global linear fit; curvature between neighbours also counts, so the
    real noise is at most this."""
    from scipy.spatial import cKDTree

    x, y = (dofs[valid] - low) / (high - low), states[valid]
    coef, *_ = np.linalg.lstsq(np.column_stack([np.ones(len(x)), dofs[valid]]), y, rcond=None)
    _, neighbour = cKDTree(x).query(x, k=2)
    j = neighbour[:, 1]
    residual = (y - y[j]) - (dofs[valid] - dofs[valid][j]) @ coef[1:]
    return np.abs(residual).mean(0) / np.sqrt(2.0)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.calibration_report", description=__doc__)
    parser.add_argument("beamline", help="the drawing (beamline YAML)")
    parser.add_argument("data", help="measured samples (.npz)")
    parser.add_argument("--out", required=True)
    parser.add_argument("--sizes", nargs="+", default=["25", "50", "100", "200", "500", "1000", "all"])
    parser.add_argument("--calibrated", help="score this calibrated file (on its own split) instead of fitting one")
    parser.add_argument(
        "--rows",
        type=cli.row_range,
        metavar="START:STOP",
        help="use only these rows of the data file (one measurement batch; the split is within them)",
    )
    parser.add_argument("--holdout", type=float, default=0.1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--restarts", type=int, default=FitSettings.restarts)
    parser.add_argument("--apertures", action="store_true", help="also fit the apertures, at the largest N")
    parser.add_argument(
        "--levers", action="store_true", help="also the twin laid out from system1's levers, fitted on each N"
    )
    parser.add_argument("--shape", type=cli.element_shape, action="append", default=[], metavar="ELEMENT=SHAPE")
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    args.command_line = " ".join(sys.argv[1:] if argv is None else argv)  # as run, from a shell or a registry
    os.environ.setdefault("TQDM_DISABLE", "1")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        beamline = optics_twin.load(args.beamline)
        data = read_dataset(args.data, beamline)
        if args.rows is not None and args.calibrated:
            raise UsageError("--rows and --calibrated: a calibrated file is scored on the rows of its own split")
        calibrated = optics_twin.load(args.calibrated) if args.calibrated else None
        train, held = (
            training_rows(calibrated, data)
            if calibrated
            else split(len(data.dofs), args.holdout, args.seed, rows=args.rows)
        )
        if args.levers and beamline.dof_names != LEVERS_DOFS:
            raise UsageError(f"--levers: lays out system1 only; {args.beamline}'s DOFs are not system1's {LEVERS_DOFS}")
    except OpticsTwinError as error:
        return error_exit(error)
    sizes = [len(train)] if calibrated else [len(train) if s == "all" else min(int(s), len(train)) for s in args.sizes]
    low, high = beamline.dof_bounds
    rows, started = [], time.perf_counter()

    def score(method, n, predicted, seconds):
        summary = error_summary(*predicted, data.states[held], data.valid[held])
        rows.append({"method": method, "samples": n, "seconds": round(seconds, 1), **flatten(summary)})
        print(f"{method:>25} N={n:5d}: held-out mean WMAE {summary['wmae_mean']:.4f} mm ({seconds:.0f} s)", flush=True)

    def score_lost_threshold(twin, fitted_rows):  # the same twin, its camera's lost threshold fitted on those rows
        if (~data.valid[fitted_rows]).sum() < MIN_LOST:  # too few of the data's losses to fit it on
            return
        t = time.perf_counter()
        fit = fit_lost_threshold(twin, data, fitted_rows, held)
        score(LOST, len(fitted_rows), predict(with_lost_threshold(twin, fit.fraction), data.dofs[held]), 0.0)
        rows[-1].update(seconds=round(time.perf_counter() - t, 1), min_arrived_fraction=fit.fraction)

    def score_apertures(twin, fitted_rows):  # the same twin, its apertures and then its lost threshold fitted
        if not args.apertures or len(fitted_rows) != sizes[-1] or (~data.valid[fitted_rows]).sum() < MIN_LOST:
            return
        t = time.perf_counter()
        cut = with_apertures(twin, fit_apertures(twin, data, fitted_rows, dict(args.shape)).apertures)
        fit = fit_lost_threshold(cut, data, fitted_rows, held)
        score(APERTURES, len(fitted_rows), predict(with_lost_threshold(cut, fit.fraction), data.dofs[held]), 0.0)
        rows[-1].update(seconds=round(time.perf_counter() - t, 1), min_arrived_fraction=fit.fraction)

    def score_levers(d, s, v):  # the layout of benchmarks.levers_layout, fitted on these samples
        t = time.perf_counter()
        twin = levers_twin(d, s)
        seconds = time.perf_counter() - t
        score(LEVERS, len(d), predict(twin, data.dofs[held]), seconds)
        t = time.perf_counter()
        fit = fit_size_readout(twin, d, s, v)
        raw = write_size_readout(twin.spec.model_dump(mode="json", exclude_none=True, warnings=False), twin, fit)
        sloped = Beamline(parse_beamline(raw, "<levers + slopes>"), "<levers + slopes>")
        score(LEVERS_SLOPES, len(d), predict(sloped, data.dofs[held]), seconds + time.perf_counter() - t)

    score("drawing", 0, predict(beamline, data.dofs[held]), 0.0)
    for n in sizes:
        rows_n = train[:n]
        d, s, v = data.dofs[rows_n], data.states[rows_n], data.valid[rows_n]
        if args.levers:
            score_levers(d, s, v)
        for name, fit in POLYNOMIALS.items():
            t = time.perf_counter()
            score(name, n, fit(d, s, v, low, high)(data.dofs[held]), time.perf_counter() - t)
        t = time.perf_counter()
        torch.manual_seed(args.seed)
        score("MLP (paper)", n, mlp_fit(beamline, d, s, v, args.seed)(data.dofs[held]), time.perf_counter() - t)
        if calibrated is not None:
            score("calibrated, geometry only", n, predict(without_slopes(calibrated), data.dofs[held]), 0.0)
            score("calibrated twin", n, predict(calibrated, data.dofs[held]), 0.0)
            score_lost_threshold(calibrated, rows_n)
            score_apertures(calibrated, rows_n)
            continue
        t = time.perf_counter()
        result = calibrate(
            beamline,
            data,
            holdout=args.holdout,
            max_samples=n,
            rows=args.rows,
            seed=args.seed,
            settings=FitSettings(seed=args.seed, restarts=args.restarts),
            show_progress=False,
        )
        seconds = time.perf_counter() - t
        geometry = result.report.get("geometry_only_held_out")
        if geometry is not None:  # the same fit before its empirical size readout (dof_slopes)
            rows.append({"method": "calibrated, geometry only", "samples": n, "seconds": round(seconds, 1)})
            rows[-1].update(flatten(geometry))
            print(f"{'calibrated, geometry only':>25} N={n:5d}: held-out mean WMAE {geometry['wmae_mean']:.4f} mm")
        score("calibrated twin", n, predict(result.beamline, data.dofs[held]), seconds)
        score_lost_threshold(result.beamline, rows_n)
        score_apertures(result.beamline, rows_n)
    batch = slice(*args.rows) if args.rows else slice(None)
    floor = noise_floor(data.dofs[batch], data.states[batch], data.valid[batch], *beamline.dof_bounds)
    write(out, rows, floor, args, time.perf_counter() - started, len(held))
    return 0


def flatten(summary: dict) -> dict:
    flat = {"wmae_mean": summary["wmae_mean"], "wmae_median": summary["wmae_median"]}
    flat.update({f"mae_{k}": v for k, v in summary["mae"].items()})
    flat.update({f"within_{k}": v for k, v in summary["within"].items()})
    flat["beam_arrival_agreement"] = summary["beam_arrival_agreement"]
    lost, spot = summary["lost_in_data"], summary["samples"] - summary["lost_in_data"]
    flat["lost_said_lost"] = summary["lost_in_data_and_model"] / lost if lost else float("nan")
    flat["spot_said_lost"] = summary["lost_in_model_only"] / spot if spot else float("nan")
    return flat


def write(out: Path, rows: list[dict], floor: np.ndarray, args, seconds: float, n_held: int) -> None:
    with open(out / "table.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(dict.fromkeys(k for r in rows for k in r)), restval="")
        writer.writeheader()
        writer.writerows(rows)
    largest = max(r["samples"] for r in rows)
    lines = [
        f"### {Path(args.beamline).stem}{' rows {}:{}'.format(*args.rows) if args.rows else ''}: "
        "held-out errors "
        f"({n_held} samples never fitted), "
        f"trained on all {largest} training samples",
        "",
        "| model | mean WMAE | MAE cx | MAE cy | MAE a | MAE b | <= 0.01 | <= 0.05 | <= 0.1 | lost, said lost | "
        "spot, said lost |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r["samples"] in (0, largest):
            lines.append(
                f"| {r['method']} | **{r['wmae_mean']:.4f}** | {r['mae_cx']:.4f} | {r['mae_cy']:.4f} | "
                f"{r['mae_a']:.4f} | {r['mae_b']:.4f} | {100 * r['within_0.01']:.1f} % | "
                f"{100 * r['within_0.05']:.1f} % | {100 * r['within_0.1']:.1f} % | "
                f"{percent(r['lost_said_lost'])} | {percent(r['spot_said_lost'])} |"
            )
    sizes = sorted({r["samples"] for r in rows if r["samples"]})
    lines += [
        "",
        "held-out mean WMAE (mm) against the number of training samples:",
        "",
        "| model | " + " | ".join(str(n) for n in sizes) + " |",
        "|---|" + "---|" * len(sizes),
    ]
    for method in MODELS:
        cells = {r["samples"]: f"{r['wmae_mean']:.4f}" for r in rows if r["method"] == method}
        if cells:
            lines.append(f"| {method} | " + " | ".join(cells.get(n, "-") for n in sizes) + " |")
    wmae_floor = 0.5 * floor[0] + 0.5 * floor[1] + floor[2] + floor[3]
    lines += [
        "",
        f"Noise floor of the data (upper bound, nearest-neighbour pairs): cx {floor[0]:.4f}, cy {floor[1]:.4f}, "
        f"a {floor[2]:.4f}, b {floor[3]:.4f} mm, i.e. a WMAE of at most {wmae_floor:.4f} mm.",
    ]
    (out / "table.md").write_text("\n".join(lines) + "\n")
    plot(out / "data_efficiency.png", rows, Path(args.beamline).stem, wmae_floor)
    command = "python -m benchmarks.calibration_report " + args.command_line
    (out / "command.txt").write_text(f"{command}\n# {seconds:.0f} s on this machine\n")
    print((out / "table.md").read_text())
    print(f"wrote {out}/table.csv, table.md, data_efficiency.png, command.txt")


def percent(fraction: float) -> str:
    return "-" if fraction != fraction else f"{100 * fraction:.1f} %"


def plot(path: Path, rows: list[dict], name: str, floor: float) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 4))
    ax = fig.subplots()
    styles = zip(MODELS, ("o-", "x-", "*", "o:", "s--", "d--", "D-", "^:", "P-", "P:"), strict=True)
    for method, style in styles:
        points = sorted((r["samples"], r["wmae_mean"]) for r in rows if r["method"] == method)
        if not points:
            continue
        ax.plot(*zip(*points, strict=True), style, label=method)
    drawing = next(r["wmae_mean"] for r in rows if r["method"] == "drawing")
    ax.axhline(drawing, color="0.4", lw=1, label=f"drawing (uncalibrated): {drawing:.3f}")
    ax.axhline(floor, color="0.7", lw=1, ls="--", label=f"noise floor, upper bound: {floor:.3f}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("training samples")
    ax.set_ylabel("held-out mean WMAE (mm)")
    ax.set_title(f"{name}: prediction of samples never fitted")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    sys.exit(main())
