"""Command line: ``python -m optics_twin.calibrate BEAMLINE --data FILE.npz --out CALIBRATED.yaml``,
``python -m optics_twin.calibrate report BEAMLINE --data FILE.npz`` and
``python -m optics_twin.calibrate size-readout CALIBRATED.yaml --data FILE.npz --out NEW.yaml`` (refit only
the empirical size readout of a calibrated file, on the samples it was fitted on). Exit status 2 on bad input."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

import numpy as np

from optics_twin import cli
from optics_twin.beamline import load
from optics_twin.calibrate import (
    GROUPS,
    FitSettings,
    calibrate,
    calibration_split,
    describe,
    predict,
    read_dataset,
    refit_size_readout,
    save,
)
from optics_twin.calibrate.data import split
from optics_twin.calibrate.errors import error_summary, format_summary
from optics_twin.checkpoint_io import atomic_write_text
from optics_twin.errors import OpticsTwinError, UsageError, error_exit
from optics_twin.schema import BeamlineError


def _groups(text: str) -> tuple[str, ...]:
    groups = tuple(g.strip() for g in text.split(",") if g.strip())
    unknown = [g for g in groups if g not in GROUPS]
    if unknown or not groups:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a comma-separated subset of {','.join(GROUPS)}")
    return groups


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = cli.Parser(
        prog="python -m optics_twin.calibrate",
        description="Calibrate a beamline to measured (DOF, state) samples, or report a beamline's error on them.",
        epilog=(
            "report mode: python -m optics_twin.calibrate report BEAMLINE --data FILE.npz [--split held-out|all]; "
            "size-readout mode: python -m optics_twin.calibrate size-readout CALIBRATED.yaml --data FILE.npz "
            "--out NEW.yaml (refit the size readout only, on the samples the file was calibrated on)"
        ),
    )
    parser.add_argument(
        "beamline",
        nargs="+",
        metavar="[report|size-readout] BEAMLINE",
        help="beamline YAML to calibrate (or 'report' and one to score, or 'size-readout' and a calibrated one)",
    )
    parser.add_argument("--data", required=True, help="dataset .npz with params (n, D) and state (n, 4)")
    parser.add_argument(
        "--convention", choices=["auto", "offsets", "absolute"], default="auto", help="how params map onto the DOFs"
    )
    parser.add_argument(
        "--out",
        type=cli.output_file_of(".yaml", ".yml"),
        help="calibrated beamline YAML to write (fit mode; required there)",
    )
    parser.add_argument("--holdout", type=float, default=0.1, help="fraction of samples held out and never fitted")
    parser.add_argument("--max-samples", type=int, default=None, help="fit on at most this many training samples")
    parser.add_argument("--seed", type=int, default=0, help="seed of the split and of the random starts")
    parser.add_argument(
        "--fit", type=_groups, default=GROUPS, metavar="GROUPS", help=f"parameter groups to fit: {','.join(GROUPS)}"
    )
    parser.add_argument(
        "--rays", type=int, default=512, help="rays per configuration while fitting (scoring uses the file's)"
    )
    parser.add_argument(
        "--iterations", type=int, default=FitSettings.iterations, help="solver iterations of the final fit"
    )
    parser.add_argument("--restarts", type=int, default=FitSettings.restarts, help="random starts besides the drawing")
    parser.add_argument(
        "--size-readout",
        choices=["linear", "none"],
        default="linear",
        help="after the geometry, fit the semi-axes' residual linearly in the DOFs (an empirical readout, "
        "docs/calibration.md), or not",
    )
    parser.add_argument(
        "--split", choices=["held-out", "all"], default="held-out", help="report mode: which samples to score"
    )
    parser.add_argument(
        "--json", type=cli.output_file_of(".json"), metavar="FILE", help="also write the report as JSON"
    )
    return parser


def _check(args) -> None:
    if args.rays < 16:
        raise UsageError(f"--rays {args.rays}: need at least 16")
    if args.iterations < 1 or args.restarts < 0:
        raise UsageError("--iterations must be >= 1 and --restarts >= 0")
    for path in [args.out, args.json]:
        if path and not Path(path).resolve().parent.is_dir():
            raise BeamlineError(f"{path}: its folder does not exist")


def _report(args, target: str) -> int:
    beamline = load(target)
    data = read_dataset(args.data, beamline, args.convention)
    rows: slice | np.ndarray = slice(None)
    note = "all samples"
    c = beamline.spec.calibration or {}
    if args.split == "held-out" and c.get("data", {}).get("sha256") == data.sha256:
        _, held = split(len(data.dofs), *calibration_split(beamline))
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


def _size_readout(args, target: str, argv: list[str]) -> int:
    beamline = load(target)
    data = read_dataset(args.data, beamline, args.convention)
    raw, report = refit_size_readout(beamline, data, "python -m optics_twin.calibrate " + shlex.join(argv))
    save(raw, args.out)
    if report["held_out"]:
        print(format_summary("geometry only, held out", report["geometry_only_held_out"]))
        print(format_summary("with size readout, held out", report["held_out"]))
    print(f"wrote {args.out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser().parse_args(argv)
    try:
        _check(args)
        if args.beamline[0] == "report":
            if len(args.beamline) != 2:
                raise BeamlineError(
                    "report mode takes one beamline: python -m optics_twin.calibrate report BEAMLINE --data FILE"
                )
            return _report(args, args.beamline[1])
        if args.beamline[0] == "size-readout":
            if len(args.beamline) != 2 or not args.out:
                raise BeamlineError(
                    "size-readout mode takes one calibrated beamline and --out: python -m optics_twin.calibrate "
                    "size-readout CALIBRATED.yaml --data FILE --out NEW.yaml"
                )
            return _size_readout(args, args.beamline[1], argv)
        if len(args.beamline) != 1:
            raise BeamlineError(f"expected one beamline file, got {' '.join(args.beamline)}")
        if not args.out:
            raise UsageError("--out CALIBRATED.yaml is required to calibrate")
        beamline = load(args.beamline[0])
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
            command="python -m optics_twin.calibrate " + " ".join(argv),
            size_readout=args.size_readout == "linear",
        )
        result.raw["calibration"]["seconds"] = round(time.perf_counter() - started, 1)
        save(result, args.out)
    except OpticsTwinError as error:
        return error_exit(error)
    print(describe(result))
    if args.json:
        atomic_write_text(args.json, json.dumps(result.report, indent=2))
    wrote = f"{args.out} and {args.json}" if args.json else args.out
    print(f"calibrated in {result.raw['calibration']['seconds']:.0f} s; wrote {wrote}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
