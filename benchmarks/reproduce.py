"""Every committed table and plot, by name: the one command that made it, and a quick variant.

    python -m benchmarks.reproduce list                    # names, folders, wall times as committed
    python -m benchmarks.reproduce headline                # the README's table, into runs/reproduce/headline
    python -m benchmarks.reproduce paper-table-system1 --quick
    python -m benchmarks.reproduce headline --into-results # overwrite results/headline (the committed copy)

Each name runs its benchmark's ``main`` with the arguments recorded here, which are the ones in the committed
folder's ``command.txt`` (checkpoints by their names in checkpoints/manifest.yaml). By default the output goes
to ``runs/reproduce/NAME`` so that the committed copy is not overwritten; ``--into-results`` writes over it.
``--quick`` runs the same code on a few pairs (what CI runs): it checks that the command still works, not its
figures. results/README.md lists every table with its date, commit and wall time.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import time
from dataclasses import dataclass, field
from pathlib import Path

from optics_twin.errors import UsageError, error_exit

AGENTS = "checkpoints/agents"
S1_CALIBRATED = "beamlines/system1_calibrated_300.yaml"
S1_LEVERS = "beamlines/system1_levers_300.yaml"  # laid out from the levers of the same 300 samples
S2_CALIBRATED = "beamlines/system2_calibrated_300.yaml"


@dataclass(frozen=True)
class Table:
    """One committed result: ``module.main(args + ["--out", folder])``; ``quick`` replaces the size options."""

    folder: str  # under results/
    module: str
    args: tuple[str, ...]
    quick: tuple[str, ...]
    what: str
    out_flag: str | None = "--out"  # None: the module takes its folder otherwise (in args), or prints
    stdout_to: str | None = None  # file in the output folder that receives what the module prints
    notes: tuple[str, ...] = field(default_factory=tuple)
    # sweep specs whose trials make the table's agents (their checkpoints are too many to ship): the full
    # command runs them first (``rl.sweep`` resumes, so finished trials are not trained again); --quick does not
    sweeps: tuple[str, ...] = ()


TABLE1_SWEEPS = {system: f"benchmarks/sweeps/table1_{system}_mlp.yaml" for system in ("system1", "system2")}
PAPER_RECIPE = tuple(f"{AGENTS}/system1_paper_recipe_{k}.pt" for k in ("attention", "no_attention", "ddpg"))


def sweep_checkpoints(spec: str, agents: tuple[str, ...], seeds: tuple[int, ...] = (0, 1, 2)) -> tuple[str, ...]:
    """The best checkpoint of each trial of the sweep ``spec`` (``rl.sweep``'s run folders)."""
    name = Path(spec).stem
    return tuple(f"runs/sweeps/{name}/trials/agent={a}-seed{s}/best.pt" for a in agents for s in seeds)


def table1_in_the_mlp(
    system: str,
    agents: tuple[str, ...],
    what: str,
    sweeps: tuple[str, ...],
    paper_goals: bool = False,
    environment: tuple[str, str, str] | None = None,
) -> Table:
    """The paper's Table 1 methods on ``system``'s Zemax-fitted MLP: 500 pairs x 3 pair seeds, BO on 30; the
    agents trained there by ``sweeps`` pooled by training seed (``--pool-training-seeds``); ``paper_goals``:
    the targets drawn as the paper's code draws its goals (``rl.benchmark --paper-goals``); ``environment``:
    another (results folder, beamline file, surrogate checkpoint) than ``system``'s own."""
    folder = f"table1_{system}_mlp" + ("_paper_goals" if paper_goals else "")
    beamline, surrogate = f"beamlines/{system}.yaml", f"checkpoints/surrogates/{system}_zemax.pt"
    if environment:
        folder, beamline, surrogate = environment
    machine: tuple[str, ...] = ("--beamline", beamline, "--backend", "surrogate", "--surrogate", surrogate)
    machine += ("--paper-system", system)
    if paper_goals:
        machine += ("--paper-goals", f"data/reference/{system}_zemax.npz")
    return Table(
        folder,
        "rl.benchmark",
        machine
        + ("--agents", *agents, "--pool-training-seeds", "--methods", "DE", "GA", "PSO", "BO")
        + ("--pairs", "500", "--seeds", "0", "1", "2", "--slow-pairs", "30", "--workers", "2"),
        (*machine, "--quick", "--methods", "PSO"),
        what,
        sweeps=sweeps,
    )


DRAWING_SWEEP = "benchmarks/sweeps/system2_drawing.yaml"
PAPER_GOALS_SWEEP = "benchmarks/sweeps/table1_system1_mlp_paper_goals.yaml"
PAPER_PROTOCOL_SWEEP = "benchmarks/sweeps/table1_system1_mlp_paper_protocol.yaml"
PAPER_NETWORK_SWEEP = "benchmarks/sweeps/table1_system1_paper_network.yaml"
PAPER_ENVIRONMENT = (
    "table1_system1_paper_network",
    "beamlines/system1_paper_moves.yaml",
    "checkpoints/surrogates/system1_zemax_paper.pt",
)

TABLES: dict[str, Table] = {
    "headline": Table(
        "headline",
        "benchmarks.headline",
        ("--pairs", "200", "--seeds", "0", "--baseline-pairs", "100"),
        ("--quick",),
        "the README's table: agents, the model-based aligner and GA on the drawing, calibrated twin, machine",
    ),
    "paper-table-system1": Table(
        "system1_raytrace",
        "rl.benchmark",
        ("--beamline", "beamlines/system1.yaml", "--backend", "raytrace", "--agents", *PAPER_RECIPE)
        + ("--pairs", "100", "--seeds", "0", "--slow-pairs", "5"),
        ("--beamline", "beamlines/system1.yaml", "--agents", PAPER_RECIPE[0], "--quick", "--methods", "DE", "model"),
        "the paper's Table 1 layout on the traced system1, every method, the paper's figures beside",
    ),
    "paper-table-system1-mlp": Table(
        "system1_surrogate_zemax",
        "rl.benchmark",
        ("--beamline", "beamlines/system1.yaml", "--backend", "surrogate")
        + ("--surrogate", "checkpoints/surrogates/system1_zemax.pt", "--model", "beamlines/system1.yaml")
        + ("--agents", f"{AGENTS}/system1_agent_paper_mlp.pt", PAPER_RECIPE[0])
        + ("--pairs", "100", "--seeds", "0", "--slow-pairs", "5"),
        ("--beamline", "beamlines/system1.yaml", "--backend", "surrogate")
        + ("--surrogate", "checkpoints/surrogates/system1_zemax.pt", "--quick", "--methods", "GA"),
        "system1 on the paper's own environment (the MLP fitted to its Zemax samples)",
    ),
    "table1-system1-mlp": table1_in_the_mlp(
        "system1",
        (*sweep_checkpoints(TABLE1_SWEEPS["system1"], ("attention", "no-attention", "ddpg")), *PAPER_RECIPE),
        "the paper's Table 1 on its own environment (system1's Zemax-fitted MLP): 3 training seeds x 500 pairs x 3",
        (TABLE1_SWEEPS["system1"],),
    ),
    "table1-system2-mlp": table1_in_the_mlp(
        "system2",
        (
            *sweep_checkpoints(TABLE1_SWEEPS["system2"], ("attention", "no-attention", "ddpg")),
            f"{AGENTS}/system2_agent.pt",
        ),
        "the same for system2 (its Zemax-fitted MLP): the paper's three agents at 3 training seeds each",
        (TABLE1_SWEEPS["system2"],),
    ),
    "table1-system1-mlp-paper-goals": table1_in_the_mlp(
        "system1",
        (
            *sweep_checkpoints(TABLE1_SWEEPS["system1"], ("attention", "no-attention", "ddpg")),
            *sweep_checkpoints(PAPER_GOALS_SWEEP, ("attention",)),
            *sweep_checkpoints(PAPER_PROTOCOL_SWEEP, ("attention", "no-attention", "ddpg")),
        ),
        "the same table, its targets drawn as the paper's code draws them (each state component uniform in a box), "
        "the attention agent trained on such targets, and the three agents trained on them with moves to 3x the ranges",
        (TABLE1_SWEEPS["system1"], PAPER_GOALS_SWEEP, PAPER_PROTOCOL_SWEEP),
        paper_goals=True,
    ),
    "table1-system1-paper-network": table1_in_the_mlp(
        "system1",
        sweep_checkpoints(PAPER_NETWORK_SWEEP, ("attention", "no-attention", "ddpg")),
        "the paper's environment: its goals, its moves (1 mm and 1 degree per unit of action, to 3x the ranges), "
        "an MLP fitted as its code fits it",
        (PAPER_NETWORK_SWEEP,),
        paper_goals=True,
        environment=PAPER_ENVIRONMENT,
    ),
    "table1-system2-mlp-paper-goals": table1_in_the_mlp(
        "system2",
        sweep_checkpoints(TABLE1_SWEEPS["system2"], ("attention", "no-attention", "ddpg")),
        "the same for system2",
        (TABLE1_SWEEPS["system2"],),
        paper_goals=True,
    ),
    "system2-drawing-agents": Table(
        "system2_drawing_agents",
        "rl.benchmark",
        ("--beamline", "beamlines/system2.yaml", "--backend", "raytrace")
        + ("--agents", *sweep_checkpoints(DRAWING_SWEEP, ("attention",)), "--pool-training-seeds", "--methods")
        + ("--pairs", "500", "--seeds", "0", "--workers", "2"),
        ("--beamline", "beamlines/system2.yaml", "--quick", "--methods", "model"),
        "system2's attention agent on the drawing (system2_agent.pt's recipe) at training seeds 0, 1, 2",
        sweeps=(DRAWING_SWEEP,),
    ),
    "paper-table-system2": Table(
        "system2_raytrace",
        "rl.benchmark",
        ("--beamline", "beamlines/system2.yaml", "--backend", "raytrace", "--agents", f"{AGENTS}/system2_agent.pt")
        + ("--methods", "DE", "GA", "PSO", "BO", "--pairs", "100", "--seeds", "0", "1", "--slow-pairs", "10"),
        ("--beamline", "beamlines/system2.yaml", "--quick", "--methods", "PSO"),
        "the paper's baselines on the traced system2",
        notes=("the committed agent row is an agent trained on system2's distilled surrogate (git show 2a82bac);",),
    ),
    "aligners-system2": Table(
        "system2_raytrace_aligners",
        "rl.benchmark",
        ("--beamline", "beamlines/system2.yaml", "--backend", "raytrace")
        + ("--methods", "NM", "CMA-ES", "LM-Broyden", "model", "--pairs", "100", "--seeds", "0"),
        ("--beamline", "beamlines/system2.yaml", "--quick", "--methods", "NM", "LM-Broyden"),
        "practitioners' optimisers and the model-based aligner on system2",
        notes=("the committed table also has an agent row (an agent no longer shipped; git show 2a82bac);",),
    ),
    "model-based-system1": Table(
        "system1_raytrace_model_based",
        "rl.benchmark",
        ("--beamline", "beamlines/system1.yaml", "--methods", "LM-Broyden", "model", "--pairs", "500")
        + ("--seeds", "0", "1", "2"),
        ("--beamline", "beamlines/system1.yaml", "--methods", "model", "--quick"),
        "the model-based aligner on the twin it models, the paper's protocol (500 x 3)",
    ),
    "model-based-system1-mlp": Table(
        "system1_surrogate_zemax_model_based",
        "rl.benchmark",
        ("--beamline", "beamlines/system1.yaml", "--backend", "surrogate")
        + ("--surrogate", "checkpoints/surrogates/system1_zemax.pt", "--model", "beamlines/system1.yaml")
        + ("--methods", "LM-Broyden", "model", "--pairs", "200", "--seeds", "0", "1", "2"),
        ("--beamline", "beamlines/system1.yaml", "--backend", "surrogate")
        + ("--surrogate", "checkpoints/surrogates/system1_zemax.pt", "--methods", "model", "--quick"),
        "the nominal twin as the model of the paper's environment (mismatched)",
    ),
    "model-based-system1-perturbed": Table(
        "system1_perturbed_model_based",
        "rl.benchmark",
        ("--beamline", "beamlines/system1_calibrated.yaml", "--perturb", "beamlines/randomization.yaml")
        + ("--machine-seed", "0", "--methods", "LM-Broyden", "model", "--pairs", "200", "--seeds", "0", "1", "2"),
        ("--beamline", "beamlines/system1_calibrated.yaml", "--perturb", "beamlines/randomization.yaml")
        + ("--methods", "model", "--quick"),
        "the calibrated twin driving a machine perturbed by what calibration leaves, with readout noise",
    ),
    "model-based-system2": Table(
        "system2_raytrace_model_based",
        "rl.benchmark",
        ("--beamline", "beamlines/system2.yaml", "--methods", "LM-Broyden", "model", "--pairs", "200")
        + ("--seeds", "0", "1", "2"),
        ("--beamline", "beamlines/system2.yaml", "--methods", "model", "--quick"),
        "the model-based aligner on system2, matched",
    ),
    "transfer-system1": Table(
        "transfer/system1_edge",
        "rl.transfer",
        ("matrix", "--system", "system1", "--pairs", "500", "--max-k", "50", "--guard", S1_CALIBRATED)
        + ("--agents", "calibrated twin=checkpoints/agents/system1_agent_calibrated.pt"),
        ("matrix", "--system", "system1", "--quick", "--agents", f"calibrated={AGENTS}/system1_agent_calibrated.pt"),
        "system1's calibrated-twin agent on the drawing, its twin and the machine stand-in, with the guard",
        notes=("the committed matrix also has a randomised agent's rows (git show 2a82bac);",),
    ),
    "transfer-system1-model-based": Table(
        "transfer/system1_model_based",
        "rl.transfer",
        ("matrix", "--system", "system1", "--pairs", "200", "--max-k", "10", "--models")
        + (
            f"model-based, levers twin (300 samples) as model={S1_LEVERS}",
            f"model-based, calibrated twin as model={S1_CALIBRATED}",
            "model-based, nominal twin as model=beamlines/system1.yaml",
        ),
        ("matrix", "--system", "system1", "--quick", "--models", f"calibrated={S1_CALIBRATED}"),
        "the model-based aligner on system1's machine stand-in, with each twin as its model",
    ),
    "transfer-system2": Table(
        "transfer/system2_dr_nomoves",
        "rl.transfer",
        ("matrix", "--system", "system2", "--machine", "twin", "--pairs", "500", "--max-k", "10", "--agents")
        + (f"calibrated twin + randomisation (system2 spec), 130k={AGENTS}/system2_agent_calibrated.pt",),
        ("matrix", "--system", "system2", "--machine", "twin", "--quick")
        + ("--agents", f"calibrated={AGENTS}/system2_agent_calibrated.pt"),
        "system2's calibrated-twin agent (randomised) judged by the traced machine stand-in",
    ),
    "transfer-system2-model-based": Table(
        "transfer/system2_model_based",
        "rl.transfer",
        ("matrix", "--system", "system2", "--machine", "twin", "--pairs", "200", "--max-k", "10", "--models")
        + (f"model-based, calibrated twin as model={S2_CALIBRATED}",),
        ("matrix", "--system", "system2", "--machine", "twin", "--quick", "--models", f"calibrated={S2_CALIBRATED}"),
        "the model-based aligner on system2's machine stand-in",
    ),
    "calibration-system1": Table(
        "calibration/system1",
        "benchmarks.calibration_report",
        ("beamlines/system1.yaml", "data/reference/system1_zemax.npz", "--sizes")
        + ("25", "50", "100", "200", "500", "1000", "all", "--restarts", "0", "--levers"),
        ("beamlines/system1.yaml", "data/reference/system1_zemax.npz", "--sizes", "25", "--restarts", "0"),
        "how the calibrated twin, fitted polynomials and the paper's MLP predict held-out samples, against N",
    ),
    "calibration-system2": Table(
        "calibration/system2",
        "benchmarks.calibration_report",
        ("beamlines/system2.yaml", "data/reference/system2_zemax.npz", "--sizes", "50", "200", "1000", "all")
        + ("--restarts", "0"),
        ("beamlines/system2.yaml", "data/reference/system2_zemax.npz")
        + ("--calibrated", "beamlines/system2_calibrated.yaml"),
        "the same for system2, whose beam Zemax loses in 5 % of its samples",
    ),
    "calibration-system2-batch": Table(
        "calibration/system2_batch_b",
        "benchmarks.calibration_report",
        ("beamlines/system2.yaml", "data/reference/system2_zemax.npz", "--rows", "464:3186")
        + ("--sizes", "50", "200", "1000", "all", "--restarts", "0", "--apertures", "--shape", "m5=rectangle"),
        ("beamlines/system2.yaml", "data/reference/system2_zemax.npz", "--rows", "464:3186", "--sizes", "25")
        + ("--restarts", "0"),
        "the same on rows 464-3185 of system2's file, its one consistent batch of Zemax samples (docs/experiments.md)",
    ),
    "bluesky-noise": Table(
        "bluesky",
        "benchmarks.camera_noise",
        (
            "beamlines/system1.yaml",
            "--agent",
            PAPER_RECIPE[0],
            "--pairs",
            "30",
            "--noise",
            "0",
            "1",
            "2",
            "3",
            "5",
            "10",
        ),
        ("beamlines/system1.yaml", "--agent", PAPER_RECIPE[0], "--pairs", "2", "--noise", "0", "1"),
        "coverage against camera noise, the aligners run as Bluesky plans",
    ),
    "xrt-agreement": Table(
        "xrt_agreement",
        "benchmarks.compare_xrt",
        ("--settings", "50", "--rays", "2000"),
        ("--settings", "1", "--rays", "100"),
        "the twin against xrt 2.0, ray by ray, on the three X-ray examples (agreement.txt)",
        out_flag=None,
        stdout_to="agreement.txt",
    ),
    "xrt-blop-widths": Table(
        "xrt_agreement",
        "benchmarks.compare_xrt",
        ("--rays", "2000"),
        ("--rays", "200"),
        "kb_blop's spot widths against each bender beside blop's own xrt model (blop_widths.md, .png)",
        out_flag="--blop-widths",
    ),
    "kb-focus": Table(
        "kb_focus",
        "benchmarks.kb_focus",
        ("--starts", "100", "--budget", "30", "--blop-starts", "30"),
        ("--quick", "--methods", "model", "nelder-mead"),
        "focusing blop's KB beamline by its benders: the model-based aligner, Nelder-Mead, blop",
    ),
}


def command(name: str, quick: bool, out: Path) -> tuple[str, list[str]]:
    """The module and the argument list that ``name`` runs."""
    table = TABLES[name]
    args = list(table.quick if quick else table.args)
    if table.out_flag:
        args += [table.out_flag, str(out)]
    return table.module, args


def takes_overwrite(parser: argparse.ArgumentParser, args: list[str]) -> bool:
    """Whether the command ``args`` of ``parser`` has ``--overwrite`` (on the subcommand they name, if any)."""
    if "--overwrite" in parser._option_string_actions:
        return True
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and args and args[0] in action.choices:
            return takes_overwrite(action.choices[args[0]], args[1:])
    return False


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.reproduce", description=__doc__.split("\n\n")[0])
    parser.add_argument("name", choices=["list", *TABLES], help="a table's name, or 'list'")
    parser.add_argument("--quick", action="store_true", help="the same code on a few pairs (what CI runs)")
    parser.add_argument("--into-results", action="store_true", help="write over the committed copy in results/")
    parser.add_argument("--out", help="output folder (default runs/reproduce/NAME[_quick])")
    parser.add_argument("--dry-run", action="store_true", help="print the command, run nothing")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.name == "list":
        for name, table in TABLES.items():
            print(f"{name:32} results/{table.folder:36} {table.what}")
        return 0
    if args.into_results and (args.quick or args.out):
        return error_exit(UsageError("--into-results writes the full table into results/: no --quick, no --out"))
    table = TABLES[args.name]
    default = Path("runs/reproduce") / (args.name + ("_quick" if args.quick else ""))
    out = Path("results") / table.folder if args.into_results else Path(args.out or default)
    module, command_args = command(args.name, args.quick, out)
    if out.is_dir() and takes_overwrite(importlib.import_module(module).build_parser(), command_args):
        command_args = [*command_args, "--overwrite"]  # regenerating a table is what this command is for
    for sweep in table.sweeps if not args.quick else ():
        print(f"first: python -m rl.sweep {sweep}")
    print(f"python -m {module} " + " ".join(repr(a) if " " in a else a for a in command_args))
    for note in table.notes:
        print(f"note: {note}")
    if args.dry_run:
        return 0
    started = time.perf_counter()
    for sweep in table.sweeps if not args.quick else ():
        code = importlib.import_module("rl.sweep").main([sweep])
        if code != 0:
            return code
    run = importlib.import_module(module).main
    if table.stdout_to:
        out.mkdir(parents=True, exist_ok=True)
        with open(out / table.stdout_to, "w") as f, contextlib.redirect_stdout(f):
            code = run(command_args)
    else:
        code = run(command_args)
    print(f"{args.name}: exit {code}, {time.perf_counter() - started:.0f} s, output in {out}")
    return code


if __name__ == "__main__":
    raise SystemExit(main())
