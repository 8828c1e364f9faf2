"""``python -m rl.transfer``: one subcommand per job of the protocol (:mod:`rl.transfer`), each a function."""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

from optics_twin import cli
from optics_twin.beamline import load
from optics_twin.checkpoint_io import atomic_write_rows, atomic_write_text
from optics_twin.errors import CheckpointError, DataError, OpticsTwinError, UsageError, error_exit
from optics_twin.schema import BeamlineError
from rl.aligners.guard import check_guard_options
from rl.checkpoints import load_agent
from rl.evaluate import evaluation_pairs
from rl.parallel import map_cells, ray_available
from rl.transfer.metrics import MAX_KS, Column, average_seeds, columns, matrix_cell
from rl.transfer.protocol import (
    Paths,
    judges_report,
    prepare,
    prepare_machine_twin,
    refit_twin_size_readout,
    spread_report,
)
from rl.transfer.report import judges_markdown, markdown, plot


def build_parser() -> cli.Parser:
    """The command-line parser, one subcommand each (also used by the docs tests to check every documented
    command): the options a subcommand takes are its own (``python -m rl.transfer matrix --help``)."""
    description = (sys.modules["rl.transfer"].__doc__ or "").split("\n\n")[0]
    parser = cli.Parser(prog="python -m rl.transfer", description=description)
    common = cli.Parser(add_help=False)
    common.add_argument("--system", choices=["system1", "system2"], default="system1", help="which beamline")
    common.add_argument("--calibration-samples", type=cli.at_least(10), default=300, help="samples a user measures")
    quick = cli.Parser(add_help=False)
    quick.add_argument("--quick", action="store_true", help="tiny settings for CI")
    seed = cli.Parser(add_help=False)
    seed.add_argument("--seed", type=cli.seed, default=0, help="seed of the fits (prepare) or of the draws (spread)")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, what: str, run, *parents: cli.Parser) -> argparse.ArgumentParser:
        sub = commands.add_parser(name, help=what, description=what, parents=[common, *parents])
        sub.set_defaults(run=run)
        return sub

    command("prepare", "make the machine stand-in (MLP) and the calibrated twin", run_prepare, quick, seed)
    what = "make a traced machine stand-in: the drawing calibrated on the machine part"
    command("machine-twin", what, run_machine_twin, quick, seed)
    command("size-readout", "refit only the twin's size readout, on the calibration part", run_size_readout)
    command("judges", "score every environment on machine samples it never saw", run_judges, quick)
    spread = command("spread", "size a randomisation spec against the twin's residual", run_spread, seed)
    spread.add_argument("--spec", default="beamlines/randomization_narrow.yaml", help="randomisation spec")
    spread.add_argument("--samples", type=cli.positive_int, default=400, help="random configurations")
    matrix = command("matrix", "evaluate agents and model-based aligners in every environment", run_matrix, quick)
    matrix.add_argument("--agents", nargs="*", default=[], metavar="LABEL=CKPT", help="rows: label=checkpoint")
    matrix.add_argument(
        "--models",
        nargs="*",
        default=[],
        metavar="LABEL=BEAMLINE",
        help="rows of the model-based aligner: label=the beamline YAML it uses as its model",
    )
    matrix.add_argument(
        "--guard",
        metavar="BEAMLINE",
        help="also evaluate every agent behind a sensor guard with this beamline as its model (rows 'LABEL + guard')",
    )
    matrix.add_argument(
        "--guard-fallback",
        action="store_true",
        help="the guard rows fall back on the model-based aligner where the guard would hold the agent still",
    )
    matrix.add_argument(
        "--machine",
        choices=["mlp", "twin"],
        default="mlp",
        help="the machine stand-in: the paper's MLP fitted to the machine part, or the drawing calibrated on it",
    )
    matrix.add_argument("--pairs", type=cli.positive_int, default=500, help="(initial, target) pairs per seed")
    matrix.add_argument("--seeds", type=cli.seed, nargs="+", default=[0], help="seeds of the pairs")
    matrix.add_argument("--max-k", type=cli.positive_int, default=max(MAX_KS), help="steps per episode")
    matrix.add_argument("--out", type=cli.results_folder, help="output folder (default results/transfer/<system>)")
    matrix.add_argument("--workers", type=cli.positive_int, default=1, help="cells at once, as Ray tasks")
    matrix.add_argument("--address", help="a running Ray cluster to spread the cells over")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    paths = Paths(args.system, args.calibration_samples)
    try:
        return args.run(args, paths, argv)
    except OpticsTwinError as error:
        return error_exit(error)


def _refuse_quick_over_shipped(args, paths: Paths) -> None:
    if not paths.data.is_file():
        raise DataError(f"{paths.data}: the reference data is not there (run from the repository root)")
    if args.quick:
        targets = [paths.machine, paths.calibrated] if args.command == "prepare" else [paths.machine_twin]
        shipped = [t for t in targets if Path(t).is_file()]
        if shipped:
            raise UsageError(
                f"{args.command} --quick would replace {', '.join(map(str, shipped))} with quick fits: "
                "it is a check of the code, for a copy of the repository"
            )


def run_prepare(args, paths: Paths, argv) -> int:
    _refuse_quick_over_shipped(args, paths)
    report = prepare(paths, args.seed, args.quick)
    print(f"machine stand-in {paths.machine}: held-out WMAE on machine samples {report['machine_heldout_wmae']:.4f} mm")
    print(f"calibrated twin {paths.calibrated} (on the {args.calibration_samples}-sample calibration part)")
    print(f"wrote {paths.machine} and {paths.calibrated}")
    return 0


def run_machine_twin(args, paths: Paths, argv) -> int:
    _refuse_quick_over_shipped(args, paths)
    held = prepare_machine_twin(paths, args.seed, args.quick)
    print(
        f"machine stand-in {paths.machine_twin}: held-out WMAE on machine samples mean "
        f"{held['wmae_mean']:.4f} mm, median {held['wmae_median']:.4f} mm"
    )
    print(f"wrote {paths.machine_twin}")
    return 0


def run_judges(args, paths: Paths, argv) -> int:
    _need_data_and_twin(paths)
    print(judges_markdown(judges_report(paths, 40 if args.quick else None), args.system))
    return 0


def run_size_readout(args, paths: Paths, argv) -> int:
    _need_data_and_twin(paths)
    fitted = refit_twin_size_readout(paths)
    residual = fitted["mean_abs_size_residual_mm"]
    print(
        f"{paths.calibrated}: size readout refitted on {fitted['samples']} calibration samples; mean |size "
        f"residual| {residual['before']:.4f} -> {residual['after']:.4f} mm"
    )
    print(f"wrote {paths.calibrated}")
    return 0


def run_spread(args, paths: Paths, argv) -> int:
    _need_data_and_twin(paths)
    report = spread_report(paths, args.spec, args.samples, args.seed)
    lines = (("spread", "spot moved by a draw of the spec"), ("residual", "twin against its calibration part"))
    for key, what in lines:
        f = report[key]
        print(f"{what:<34} WMAE median {f['median']:.4f}  mean {f['mean']:.4f}  p90 {f['p90']:.4f} mm")
    print(
        f"({args.spec} around {paths.calibrated}: {report['samples'][0]} randomised configurations with a "
        f"beam; {report['samples'][1]} calibration samples)"
    )
    return 0


def _labelled_files(items: list[str], option: str, what: str) -> dict[str, str]:
    files = dict(item.split("=", 1) for item in items) if items else {}
    if any(not Path(p).is_file() for p in files.values()):
        raise UsageError(f"{option}: no such {what} among {list(files.values())}")
    return files


def run_matrix(args, paths: Paths, argv) -> int:
    started = time.perf_counter()
    machine_file, maker = (paths.machine_twin, "machine-twin") if args.machine == "twin" else (paths.machine, "prepare")
    for needed in (paths.calibrated, machine_file):
        if not needed.is_file():
            raise UsageError(f"{needed}: not there; make it with: python -m rl.transfer {maker} --system {args.system}")
    agents = _labelled_files(args.agents, "--agents", "checkpoint")
    models = _labelled_files(args.models, "--models", "beamline")
    if args.guard and not Path(args.guard).is_file():
        raise UsageError(f"--guard {args.guard}: no such beamline file")
    check_guard_options(args.guard, args.guard_fallback)
    pairs_n = 8 if args.quick else args.pairs
    environments = columns(paths, args.max_k, args.machine)
    _check_rows_fit(environments, agents, models, args)
    cells = matrix_cells(args, environments, agents, models, pairs_n)
    if ray_available(args.workers, args.address):
        print(f"{len(cells)} cells as Ray tasks ({args.address or f'{args.workers} local CPUs'})", flush=True)
    rows = average_seeds(map_cells(matrix_cell, cells, args.workers, args.address))
    out = Path(args.out or f"results/transfer/{args.system}")
    out.mkdir(parents=True, exist_ok=True)
    command = "python -m rl.transfer " + shlex.join(argv if argv is not None else sys.argv[1:])
    try:  # each file whole or not at all; a full disk is one line
        if rows:
            atomic_write_rows(out / "matrix.csv", rows)
            atomic_write_text(out / "matrix.md", markdown(rows, args.system, pairs_n, args.seeds))
            plot(rows, out / "matrix.png", args.system)
            print((out / "matrix.md").read_text())
        atomic_write_text(out / "command.txt", f"{command}\n# {time.perf_counter() - started:.0f} s\n")
    except OSError as error:
        raise UsageError(f"{out}: cannot write the results ({error.strerror}); no file was cut short") from None
    print(f"wrote {out}/" + ("matrix.csv, matrix.md, matrix.png, " if rows else "") + "command.txt")
    return 0


def _check_rows_fit(environments: list[Column], agents: dict, models: dict, args) -> None:
    """Every input checked here, before any cell runs (in a worker or not)."""
    dof_names = environments[0].task.backend.beamline.dof_names
    for checkpoint in agents.values():
        if load_agent(checkpoint)[1]["dof_names"] != dof_names:
            raise CheckpointError(f"{checkpoint}: its DOFs are not {args.system}'s")
    for model in models.values():
        if load(model).dof_names != dof_names:
            raise BeamlineError(f"{model}: its DOFs are not {args.system}'s")
    if args.guard:
        load(args.guard)


def matrix_cells(args, environments: list[Column], agents: dict, models: dict, pairs_n: int) -> list[tuple]:
    """The arguments of every :func:`matrix_cell`: per column and seed, each agent (and its guarded row) and
    each model, on the same seeded pairs."""
    setting = (args.system, args.calibration_samples, args.max_k, args.machine)
    guard_label = " + guard + model fallback" if args.guard_fallback else " + guard"
    cells = []
    for index, column in enumerate(environments):
        for seed in args.seeds:
            pairs = evaluation_pairs(column.task, pairs_n, seed)
            for label, checkpoint in agents.items():
                cells.append((setting, index, seed, pairs, label, checkpoint, "agent", None, False))
                if args.guard:
                    guarded_cell = (label + guard_label, checkpoint, "agent", args.guard, args.guard_fallback)
                    cells.append((setting, index, seed, pairs, *guarded_cell))
            for label, model in models.items():
                cells.append((setting, index, seed, pairs, label, model, "model", None, False))
    return cells


def _need_data_and_twin(paths: Paths) -> None:
    if not paths.data.is_file() or not paths.calibrated.is_file():
        raise UsageError(f"{paths.data} and {paths.calibrated} are both needed (make the twin with prepare)")
