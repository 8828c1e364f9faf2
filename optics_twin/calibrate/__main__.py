"""Command line, one subcommand per job (exit status 2 on bad input):

    python -m optics_twin.calibrate fit BEAMLINE --data FILE.npz --out CALIBRATED.yaml
    python -m optics_twin.calibrate report BEAMLINE --data FILE.npz [--split held-out|all]
    python -m optics_twin.calibrate size-readout CALIBRATED.yaml --data FILE.npz --out NEW.yaml
    python -m optics_twin.calibrate lost-threshold CALIBRATED.yaml --data FILE.npz --out NEW.yaml
    python -m optics_twin.calibrate apertures CALIBRATED.yaml --data FILE.npz --out NEW.yaml [--shape m5=rectangle]

``fit`` is the default: ``python -m optics_twin.calibrate BEAMLINE --data ... --out ...`` (the form every
calibrated file's ``calibration.command`` records) runs it. ``size-readout`` refits only the empirical size
readout of a calibrated file, on the samples it was fitted on; ``lost-threshold`` fits the fraction of the
beam below which its camera reports "beam lost" (``optics_twin.calibrate.lost_threshold``) on the same samples;
``apertures`` fits every mirror's clear aperture and the sensor's size to where the data lost the beam, then
that threshold (``optics_twin.calibrate.apertures``).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from optics_twin import cli
from optics_twin.beamline import load
from optics_twin.calibrate import (
    GROUPS,
    FitSettings,
    _rounded,
    calibrate,
    describe,
    predict,
    read_dataset,
    refit_size_readout,
    save,
    training_rows,
)
from optics_twin.calibrate.apertures import (
    ApertureSettings,
    fit_apertures,
    with_apertures,
    write_apertures,
    write_provenance,
)
from optics_twin.calibrate.errors import error_summary, format_summary
from optics_twin.calibrate.lost_threshold import fit_lost_threshold, with_lost_threshold, write_lost_threshold
from optics_twin.calibrate.size_readout import without_slopes
from optics_twin.checkpoint_io import atomic_write_text
from optics_twin.errors import OpticsTwinError, UsageError, error_exit


def _groups(text: str) -> tuple[str, ...]:
    groups = tuple(g.strip() for g in text.split(",") if g.strip())
    unknown = [g for g in groups if g not in GROUPS]
    if unknown or not groups:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a comma-separated subset of {','.join(GROUPS)}")
    return groups


COMMANDS = ("fit", "report", "size-readout", "lost-threshold", "apertures")


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser, one subcommand each with only its own options (also used by the docs tests
    to check every documented command; :func:`main` adds ``fit`` where no subcommand is named)."""
    parser = cli.Parser(
        prog="python -m optics_twin.calibrate",
        description="Calibrate a beamline to measured (DOF, state) samples, or report a beamline's error on them.",
    )
    data = cli.Parser(add_help=False)
    data.add_argument("--data", required=True, help="dataset .npz with params (n, D) and state (n, 4)")
    data.add_argument(
        "--convention", choices=["auto", "offsets", "absolute"], default="auto", help="how params map onto the DOFs"
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, what: str, run) -> argparse.ArgumentParser:
        sub = commands.add_parser(name, help=what, description=what, parents=[data])
        sub.set_defaults(run=run)
        return sub

    fit = command("fit", "calibrate a beamline file to the samples (the default command)", _fit)
    fit.add_argument("beamline", help="beamline YAML to calibrate")
    fit.add_argument("--out", type=cli.output_file_of(".yaml", ".yml"), required=True, help="calibrated YAML to write")
    fit.add_argument("--holdout", type=cli.fraction, default=0.1, help="fraction of samples held out and never fitted")
    fit.add_argument("--max-samples", type=cli.positive_int, default=None, help="fit on at most this many samples")
    fit.add_argument(
        "--rows",
        type=cli.row_range,
        default=None,
        metavar="START:STOP",
        help="fit and judge only these rows of the data file (one batch of measurements; STOP exclusive)",
    )
    fit.add_argument("--seed", type=cli.seed, default=0, help="seed of the split and of the random starts")
    fit.add_argument(
        "--fit", type=_groups, default=GROUPS, metavar="GROUPS", help=f"parameter groups to fit: {','.join(GROUPS)}"
    )
    fit.add_argument(
        "--rays", type=cli.at_least(16), default=512, help="rays per configuration while fitting (scoring: the file's)"
    )
    fit.add_argument(
        "--iterations", type=cli.positive_int, default=FitSettings.iterations, help="solver iterations of the fit"
    )
    fit.add_argument(
        "--restarts", type=cli.nonnegative_int, default=FitSettings.restarts, help="random starts besides the drawing"
    )
    fit.add_argument(
        "--size-readout",
        choices=["linear", "none"],
        default="linear",
        help="after the geometry, fit the semi-axes' residual linearly in the DOFs (an empirical readout, "
        "docs/calibration.md), or not",
    )
    fit.add_argument("--json", type=cli.output_file_of(".json"), metavar="FILE", help="also write the report as JSON")
    report = command("report", "score a beamline file on the samples (a calibrated one on those it held out)", _report)
    report.add_argument("beamline", help="beamline YAML to score")
    report.add_argument("--split", choices=["held-out", "all"], default="held-out", help="which samples to score")
    report.add_argument(
        "--json", type=cli.output_file_of(".json"), metavar="FILE", help="also write the report as JSON"
    )
    readout = command(
        "size-readout", "refit only a calibrated file's size readout, on its fitted samples", _size_readout
    )
    readout.add_argument("beamline", metavar="CALIBRATED", help="calibrated beamline YAML")
    readout.add_argument("--out", type=cli.output_file_of(".yaml", ".yml"), required=True, help="YAML to write")
    lost = command(
        "lost-threshold", "fit the fraction of the beam below which the camera reports it lost", _lost_threshold
    )
    lost.add_argument("beamline", metavar="CALIBRATED", help="calibrated beamline YAML")
    lost.add_argument("--out", type=cli.output_file_of(".yaml", ".yml"), required=True, help="YAML to write")
    lost.add_argument(
        "--max-false",
        type=cli.fraction,
        default=0.02,
        help="largest fraction of the fitted samples with a spot that may be called lost (default: 0.02)",
    )
    apertures = command(
        "apertures",
        "fit the mirrors' clear apertures and the sensor's size to where the data lost the beam, then the "
        "camera's lost threshold",
        _apertures,
    )
    apertures.add_argument("beamline", metavar="CALIBRATED", help="calibrated beamline YAML")
    apertures.add_argument("--out", type=cli.output_file_of(".yaml", ".yml"), required=True, help="YAML to write")
    apertures.add_argument(
        "--shape",
        type=cli.element_shape,
        action="append",
        default=[],
        metavar="ELEMENT=SHAPE",
        help="fit this element's aperture as a circle or a rectangle (default: the file's shape); repeatable",
    )
    apertures.add_argument(
        "--rays", type=cli.at_least(16), default=ApertureSettings.rays, help="rays per sample in the fit"
    )
    apertures.add_argument(
        "--steps", type=cli.positive_int, default=ApertureSettings.steps, help="optimiser steps of the fit"
    )
    apertures.add_argument(
        "--fraction",
        type=cli.fraction,
        default=ApertureSettings.fraction,
        help="the camera's threshold the losses are fitted under (a fraction of the rays); refitted afterwards",
    )
    apertures.add_argument(
        "--max-false",
        type=cli.fraction,
        default=0.02,
        help="as for lost-threshold: the false-alarm cap of the threshold refitted on the fitted apertures",
    )
    return parser


def _check_folders(args) -> None:
    for path in [getattr(args, "out", None), getattr(args, "json", None)]:
        if path and not Path(path).resolve().parent.is_dir():
            raise UsageError(f"{path}: its folder does not exist")


def _report(args, argv: list[str]) -> int:
    target = args.beamline
    beamline = load(target)
    data = read_dataset(args.data, beamline, args.convention)
    rows: slice | np.ndarray = slice(None)
    note = "all samples"
    c = beamline.spec.calibration or {}
    if args.split == "held-out" and c.get("data", {}).get("sha256") == data.sha256:
        _, held = training_rows(beamline, data)
        rows, note = held, f"the {len(held)} samples its calibration held out"
    elif args.split == "held-out":
        note = "all samples (this file was not calibrated on this dataset, so none of them were fitted)"
    summary = error_summary(*predict(beamline, data.dofs[rows]), data.states[rows], data.valid[rows])
    print(f"{target} on {args.data} ({data.convention} params), {note}:")
    print(format_summary("  error", summary))
    if args.json:
        atomic_write_text(args.json, json.dumps(summary, indent=2))
        print(f"wrote {args.json}")
    return 0


def _size_readout(args, argv: list[str]) -> int:
    beamline = load(args.beamline)
    data = read_dataset(args.data, beamline, args.convention)
    raw, report = refit_size_readout(beamline, data, "python -m optics_twin.calibrate " + shlex.join(argv))
    save(raw, args.out)
    if report["held_out"]:
        print(format_summary("geometry only, held out", report["geometry_only_held_out"]))
        print(format_summary("with size readout, held out", report["held_out"]))
    print(f"wrote {args.out}")
    return 0


def rescore(raw: dict, changed, data, held: np.ndarray) -> None:
    """The file's held-out figures (and its geometry-only ones, where it has a size readout) become those of
    ``changed``, the beamline with its new camera or apertures."""
    if not len(held):
        return
    c = raw["calibration"]
    c["held_out"] = _rounded(error_summary(*predict(changed, data.dofs[held]), data.states[held], data.valid[held]))
    if c.get("size_readout"):
        geometry = predict(without_slopes(changed), data.dofs[held])
        c["size_readout"]["geometry_only_held_out"] = _rounded(
            error_summary(*geometry, data.states[held], data.valid[held])
        )


def _lost_threshold(args, argv: list[str]) -> int:
    beamline = load(args.beamline)
    data = read_dataset(args.data, beamline, args.convention)
    train, held = training_rows(beamline, data)
    fit = fit_lost_threshold(beamline, data, train, held, args.max_false)
    raw = write_lost_threshold(
        beamline.spec.model_dump(mode="json", exclude_none=True, warnings=False),
        fit,
        "python -m optics_twin.calibrate " + shlex.join(argv),
    )
    rescore(raw, with_lost_threshold(beamline, fit.fraction), data, held)
    save(raw, args.out)
    print(
        f"beam lost below {fit.fraction:.2f} of the rays: of the data's lost samples it catches "
        f"{100 * fit.caught_fitted:.1f} % of {fit.lost_fitted} fitted and {100 * fit.caught_held_out:.1f} % of "
        f"{fit.lost_held_out} held out; it calls {100 * fit.false_fitted:.1f} % / {100 * fit.false_held_out:.1f} % "
        "of those with a spot lost"
    )
    print(f"wrote {args.out}")
    return 0


def _apertures(args, argv: list[str]) -> int:
    beamline = load(args.beamline)
    data = read_dataset(args.data, beamline, args.convention)
    train, held = training_rows(beamline, data)
    settings = ApertureSettings(rays=args.rays, steps=args.steps, fraction=args.fraction)
    with tqdm(total=settings.steps, desc="fitting apertures", unit="step", leave=False) as bar:
        fit = fit_apertures(beamline, data, train, dict(args.shape), settings, progress=lambda *_: bar.update())
    fitted = with_apertures(beamline, fit.apertures)
    threshold = fit_lost_threshold(fitted, data, train, held, args.max_false)
    command = "python -m optics_twin.calibrate " + shlex.join(argv)
    raw = write_apertures(beamline.spec.model_dump(mode="json", exclude_none=True, warnings=False), fit.apertures)
    raw = write_lost_threshold(write_provenance(raw, fit, settings, command), threshold, command)
    rescore(raw, with_lost_threshold(fitted, threshold.fraction), data, held)
    save(raw, args.out)
    print(f"apertures fitted in {fit.seconds:.0f} s (mm; drawing -> fitted):")
    for name, drawn in fit.drawing.items():
        print(f"  {name}: {drawn} -> {fit.apertures[name]}")
    print(
        f"beam lost below {threshold.fraction:.2f} of the rays: of the data's lost samples it catches "
        f"{100 * threshold.caught_fitted:.1f} % of {threshold.lost_fitted} fitted and "
        f"{100 * threshold.caught_held_out:.1f} % of {threshold.lost_held_out} held out; it calls "
        f"{100 * threshold.false_fitted:.1f} % / {100 * threshold.false_held_out:.1f} % of those with a spot lost"
    )
    print(f"wrote {args.out}")
    return 0


def _fit(args, argv: list[str]) -> int:
    beamline = load(args.beamline)
    data = read_dataset(args.data, beamline, args.convention)
    started = time.perf_counter()
    settings = FitSettings(seed=args.seed, iterations=args.iterations, restarts=args.restarts)
    result = calibrate(
        beamline,
        data,
        groups=args.fit,
        holdout=args.holdout,
        max_samples=args.max_samples,
        seed=args.seed,
        n_rays=args.rays,
        settings=settings,
        rows=args.rows,
        command="python -m optics_twin.calibrate " + " ".join(argv),
        size_readout=args.size_readout == "linear",
    )
    result.raw["calibration"]["seconds"] = round(time.perf_counter() - started, 1)
    save(result, args.out)
    print(describe(result))
    if args.json:
        atomic_write_text(args.json, json.dumps(result.report, indent=2))
    wrote = f"{args.out} and {args.json}" if args.json else args.out
    print(f"calibrated in {result.raw['calibration']['seconds']:.0f} s; wrote {wrote}")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    named = argv[0] in (*COMMANDS, "-h", "--help") if argv else True
    args = build_parser().parse_args(argv if named else ["fit", *argv])
    try:
        _check_folders(args)
        return args.run(args, argv)
    except OpticsTwinError as error:
        return error_exit(error)


if __name__ == "__main__":
    sys.exit(main())
