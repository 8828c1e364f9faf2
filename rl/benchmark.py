"""The paper's Table 1 on the twin: agents against DE, GA, PSO and BO, on coverage and avg(k).

    python -m rl.benchmark --beamline beamlines/system1.yaml --backend raytrace \\
        --agents runs/system1-attention-42/best.pt runs/system1-no-attention-42/best.pt runs/system1-ddpg-42/best.pt
    python -m rl.benchmark --beamline beamlines/system1.yaml --quick        # a small version, for CI

Every method runs on the same seeded set of (initial configuration, target) pairs, drawn with the
environment's reset rules, for each ``--seeds`` value (defaults: 500 pairs x 3 seeds, the paper's
protocol), for up to max(k) = 50 iterations. An agent's iteration is one step (one measurement); the
baselines' are described in :mod:`rl.baselines`. From each method's best-so-far WMAE curves it reports,
for epsilon in {0.05, 0.1} mm and max(k) in {10, 20, 50}: coverage (fraction of pairs reaching
WMAE <= epsilon within max(k) iterations), avg(k) (mean iterations to get there, max(k) if never) and
the mean number of beam measurements that took, each as the mean and standard deviation over seeds.

Writes into ``--out`` (default ``results/<beamline>_<backend>``): ``table.csv`` (one row per method x
epsilon x max(k)), ``table.md`` (laid out like the paper's Table 1, with the paper's figures beside
ours where ``--paper-figures`` has them), ``coverage.png`` (coverage against iterations per method)
and ``command.txt``.
"""

from __future__ import annotations

import csv
import functools
import shlex
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from optics_twin import cli
from optics_twin.backends import make_backend
from optics_twin.beamline import load
from optics_twin.checkpoint_io import atomic_write, atomic_write_rows, atomic_write_text, check_same_beamline
from optics_twin.errors import OpticsTwinError, UsageError, error_exit
from optics_twin.extras import require_baselines
from optics_twin.randomize import PerturbedBackend, RandomizationSpec
from rl.aligners.policy import PolicyView
from rl.baselines import METHODS, BaselineSettings, coverage_and_avg_k, run_method
from rl.checkpoints import load_agent, trained_travel
from rl.env import AlignmentTask
from rl.evaluate import environment_label, evaluation_pairs, run_episodes, sample_sd
from rl.parallel import map_cells, ray_available

EPSILONS = (0.05, 0.1)
MAX_KS = (10, 20, 50)
AGENT_LABELS = {"attention": "Ours (action attention)", "no-attention": "w/o att", "ddpg": "DDPG"}
PAPER_NAMES = {"Ours (action attention)": "OURS"}


def paper_name(row: str) -> str:
    """The paper's name for a row (its Table 1 calls the attention agent OURS), without our annotations."""
    base = row.split(" [")[0].split(" (")[0] if not row.startswith("Ours") else "Ours (action attention)"
    return PAPER_NAMES.get(base, base)


def agent_row_labels(checkpoints: list[str], environment: str, pool: bool = False) -> dict[str, str]:
    """One table row per checkpoint: the agent's kind (and what it trained on, if not this environment),
    with the file's name added wherever two checkpoints would otherwise share a label; with ``pool``,
    checkpoints that share one are one row instead, its training seeds (their number in brackets)."""
    labels = {checkpoint: agent_label(load_agent(checkpoint)[1], environment) for checkpoint in checkpoints}
    counts: dict[str, int] = {}
    for label in labels.values():
        counts[label] = counts.get(label, 0) + 1
    if pool:
        return {c: (f"{lab} ({counts[lab]} training seeds)" if counts[lab] > 1 else lab) for c, lab in labels.items()}
    return {c: (f"{lab} ({Path(c).stem})" if counts[lab] > 1 else lab) for c, lab in labels.items()}


def curves_of(cells: list[tuple], results: list[tuple], pooled: set[str]) -> tuple[dict, dict, dict]:
    """The table's ``{row: [(best, measurements), ...]}`` from the cells' results, and each row's seconds and
    episodes. A row's runs are its seeds; where the cell's method or checkpoint is in ``pooled``, one run per
    checkpoint instead, its pairs of every seed together (a row of training seeds, the ± over them)."""
    parts: dict[str, dict] = {}
    seconds: dict[str, float] = {}
    episodes: dict[str, int] = {}
    for (_, seed, name, *_), (row, best, measurements, spent) in zip(cells, results, strict=True):
        part = name if name in pooled else seed
        parts.setdefault(row, {}).setdefault(part, []).append((best, measurements))
        seconds[row] = seconds.get(row, 0.0) + spent
        episodes[row] = episodes.get(row, 0) + len(best)
    curves: dict[str, list] = {}
    for row, runs in parts.items():
        curves[row] = []
        for pieces in runs.values():
            if any(not np.array_equal(m, pieces[0][1]) for _, m in pieces):
                raise ValueError(f"{row}: pooled runs count their measurements differently")
            curves[row].append((np.concatenate([b for b, _ in pieces]), pieces[0][1]))
    return curves, seconds, episodes


def agent_curves(checkpoint: str, task: AlignmentTask, pairs, max_k: int, environment: str):
    """Best-so-far WMAE per pair for one agent; ``environment`` is the benchmark's (environment_label)."""
    agent, saved = load_agent(checkpoint)
    check_same_beamline(task.backend.beamline, saved, "agent")
    task = task.with_travel(trained_travel(saved))
    with torch.no_grad():
        result = run_episodes(agent, task, pairs, max_k, 1e-12, PolicyView.of(saved["config"]))
    best = np.minimum.accumulate(result.history, axis=1)
    return agent_label(saved, environment), best, 1 + np.arange(max_k + 1)


def agent_label(saved: dict, environment: str) -> str:
    """An agent's row name: its kind, and what it trained on where that is not ``environment``
    (environment_label; the paper's goals too, ``rl.train --paper-goals``), so that rows stay distinct."""
    label = AGENT_LABELS.get(saved["agent_kind"], saved["agent_kind"])
    trained_on = environment_label(saved["config"]["backend"], saved["config"].get("surrogate"))
    if saved["config"].get("paper_goals"):
        trained_on += ", the paper's goals"
    travel = trained_travel(saved)
    if travel != 1.0:
        trained_on += f", moves to {travel:g}x the ranges"
    return label if trained_on == environment else f"{label} [trained on {trained_on}]"


def summarise(curves: dict, max_ks=MAX_KS, epsilons=EPSILONS, seconds_per_episode: dict | None = None) -> list[dict]:
    """Rows of the table from ``{method: [(best_wmae, measurements), ...per seed]}``."""
    rows = []
    seconds_per_episode = seconds_per_episode or {}
    for method, runs in curves.items():
        for epsilon in epsilons:
            for max_k in max_ks:
                per_seed, spent, successes = [], 0.0, 0
                for best, measurements in runs:
                    coverage, avg_k, first = coverage_and_avg_k(best, epsilon, max_k)
                    per_seed.append((coverage, avg_k, measurements[first].mean()))
                    spent += measurements[first].sum()
                    successes += int(round(coverage * len(best)))
                values = np.array(per_seed)
                rows.append(
                    {
                        "method": method,
                        "epsilon": epsilon,
                        "max_k": max_k,
                        "coverage": values[:, 0].mean(),
                        "coverage_std": sample_sd(values[:, 0]),
                        "avg_k": values[:, 1].mean(),
                        "avg_k_std": sample_sd(values[:, 1]),
                        "avg_measurements": values[:, 2].mean(),
                        "measurements_per_success": spent / successes if successes else float("inf"),
                        "seconds_per_episode": seconds_per_episode.get(method, float("nan")),
                        "pairs": int(np.mean([len(best) for best, _ in runs])),
                        "seeds": len(runs),
                    }
                )
    return rows


def read_paper_figures(path: Path | None, system: str) -> dict:
    """``{(method, epsilon, max_k): (coverage, avg_k)}`` for ``system`` from a CSV; empty cells are unknown."""
    if path is None or not path.exists():
        return {}
    figures = {}
    with open(path) as handle:
        for row in csv.DictReader(line for line in handle if not line.startswith("#")):
            if row["system"] == system and row["coverage"] and row["avg_k"]:
                figures[(row["method"], float(row["epsilon"]), int(row["max_k"]))] = (
                    float(row["coverage"]),
                    float(row["avg_k"]),
                )
    return figures


def markdown_table(rows: list[dict], paper: dict, title: str, pooled: bool = False) -> str:
    """Methods as rows; for each epsilon and max(k) a 'coverage / avg(k)' cell, ours then the paper's;
    ``pooled``: the agent rows' runs are training seeds (``--pool-training-seeds``), said in the heading."""
    max_ks = sorted({r["max_k"] for r in rows})
    columns = [(e, k) for e in EPSILONS for k in max_ks]
    header = "| method | " + " | ".join(f"eps {e}, max(k) {k}" for e, k in columns) + " |"
    # one seed has no spread to print: "±0.000" beside the paper's 500 x 3 would read as a measured one
    what = "mean ± sample std over seeds" if max(int(r["seeds"]) for r in rows) > 1 else "one seed, no spread"
    if pooled:
        what += " (agents: over their training seeds, each on every seed's pairs; the rest: over pair seeds)"
    lines = [
        f"### {title}",
        "",
        f"coverage / avg(k) (ours, {what}; paper's below in italics where known)",
        "",
        header,
        "|---|" + "---|" * len(columns),
    ]
    methods = list(dict.fromkeys(r["method"] for r in rows))
    by_key = {(r["method"], r["epsilon"], r["max_k"]): r for r in rows}
    for method in methods:
        cells = []
        for e, k in columns:
            r = by_key[(method, e, k)]
            spread = f"±{r['coverage_std']:.3f}" if r["seeds"] > 1 else ""
            cell = f"{r['coverage']:.3f}{spread} / {r['avg_k']:.2f}"
            if (paper_name(method), e, k) in paper:
                pc, pk = paper[(paper_name(method), e, k)]
                cell += f"<br>*paper {pc:.3f} / {pk:.2f}*"
            cells.append(cell)
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    measurement_rows = [
        f"| {m} | " + " | ".join(f"{by_key[(m, e, k)]['avg_measurements']:.0f}" for e, k in columns) + " |"
        for m in methods
    ]
    first = {m: by_key[(m, EPSILONS[0], max_ks[0])] for m in methods}
    per_success_rows = [
        f"| {m} | "
        + " | ".join(f"{by_key[(m, e, k)]['measurements_per_success']:.1f}" for e, k in columns)
        + f" | {first[m]['seconds_per_episode']:.3f} | {first[m]['pairs']} |"
        for m in methods
    ]
    lines += [
        "",
        "mean beam measurements to reach epsilon (or spent in max(k) iterations)",
        "",
        header,
        "|---|" + "---|" * len(columns),
        *measurement_rows,
        "",
        "beam measurements per success (all measurements spent / episodes that reached epsilon), wall time "
        "per episode (s, this machine, all max(k) iterations) and pairs per seed",
        "",
        header[:-1] + "| s / episode | pairs |",
        "|---|" + "---|" * (len(columns) + 2),
        *per_success_rows,
    ]
    if paper:
        lines += [
            "",
            "*paper*: the figures printed in the paper's Table 1 for the row's method, measured on its own "
            "environment (an MLP fitted to its Zemax samples), 500 experiments x 3 seeds; rows without one are "
            "methods the paper did not run.",
        ]
    else:
        lines += ["", "No paper figures were found (--paper-figures) to print beside ours."]
    return "\n".join(lines) + "\n"


def plot_coverage(curves: dict, path: Path, title: str) -> None:
    from matplotlib.figure import Figure  # drawn straight to a file: no pyplot, no backend switched

    fig = Figure(figsize=(11, 4))
    axes = fig.subplots(1, len(EPSILONS), sharey=True)
    for ax, epsilon in zip(axes, EPSILONS, strict=True):
        for method, runs in curves.items():
            curve = np.mean([(best <= epsilon).mean(axis=0) for best, _ in runs], axis=0)
            ax.plot(np.arange(len(curve)), curve, label=method, lw=1.5)
        ax.set_title(f"{title}: epsilon {epsilon} mm")
        ax.set_xlabel("iterations (agent steps, generations, BO queries)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("coverage")
    axes[0].set_ylim(0, 1.02)
    axes[-1].legend(fontsize=8)
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=120))  # whole or not at all


ALIGNERS = ("LM-Broyden", "model")
"""Model-based methods: they need a model beamline (``--model``, by default the benchmarked one)."""
SLOW = ("BO", "TuRBO")  # sequential per pair and per query: --slow-pairs limits them


def build_parser() -> cli.Parser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = cli.Parser(prog="python -m rl.benchmark", description=__doc__.split("\n\n")[0])
    parser.add_argument("--beamline", default="beamlines/system1.yaml", help="beamline YAML (the machine's DOFs)")
    parser.add_argument("--backend", default="raytrace", choices=["raytrace", "surrogate"], help="the machine")
    parser.add_argument("--surrogate", help="surrogate checkpoint, for --backend surrogate")
    parser.add_argument("--model", help="beamline YAML the model-based methods use (default: --beamline)")
    parser.add_argument(
        "--perturb",
        metavar="SPEC",
        help="the machine is --beamline with one draw of this randomisation spec's errors and readout noise "
        "(docs/sim2real.md); the model stays --beamline (or --model): a calibrated file driving its machine",
    )
    parser.add_argument("--machine-seed", type=cli.seed, default=0, help="seed of the --perturb draw and its noise")
    parser.add_argument("--agents", nargs="*", default=[], metavar="CKPT", help="agent checkpoints, one row each")
    parser.add_argument(
        "--pool-training-seeds",
        action="store_true",
        help="checkpoints of one agent kind trained on one environment make one row: each scored on the pairs of "
        "every --seeds together, the ± over the checkpoints (their training seeds), as the paper's 3 seeds",
    )
    choices = [*METHODS, *ALIGNERS]
    parser.add_argument("--methods", nargs="*", default=choices, choices=choices, help="baselines and aligners")
    parser.add_argument("--pairs", type=cli.positive_int, default=None, help="(initial, target) pairs per seed [500]")
    parser.add_argument("--seeds", type=cli.seed, nargs="+", default=None, help="seeds of the pairs [0 1 2]")
    parser.add_argument(
        "--slow-pairs",
        "--bo-pairs",
        dest="slow_pairs",
        type=cli.positive_int,
        default=None,
        help="run the sequential BO methods (BO, TuRBO) on only the first N pairs",
    )
    parser.add_argument("--max-k", type=cli.positive_int, default=None, help="iterations per run [50]")
    parser.add_argument(
        "--quick",
        action="store_true",
        help="small defaults for CI: 4 pairs (slow methods 1), 1 seed, max(k) 10, populations of 6",
    )
    parser.add_argument(
        "--out", type=cli.results_folder, help="output folder (default: a new runs/benchmark/<beamline>_<machine>[-N])"
    )
    parser.add_argument("--paper-figures", default="data/reference/paper_table1.csv", help="the paper's Table 1 (CSV)")
    parser.add_argument(
        "--paper-system",
        metavar="NAME",
        help="whose rows of --paper-figures to print beside ours (system1 or system2; default: the beamline's name, "
        "so a variant such as system1_paper_moves.yaml names the system it stands for)",
    )
    parser.add_argument(
        "--paper-goals",
        metavar="NPZ",
        type=cli.existing_file,
        help="targets drawn as the paper's code draws its goals: each state component uniform in the box of this "
        "file's states (its samples, e.g. data/reference/system1_zemax.npz), not the spot of a configuration",
    )
    parser.add_argument(
        "--workers", type=cli.positive_int, default=1, help="cells at once, as Ray tasks on a local Ray ([scale] extra)"
    )
    parser.add_argument("--address", help="a running Ray cluster to spread the cells over ('auto', or HOST:PORT)")
    return parser


def fresh_folder(base: Path) -> Path:
    """``base``, or ``base-2``, ``base-3``, ... : a folder that does not exist yet (no run is overwritten)."""
    candidate, k = base, 1
    while candidate.exists():
        k += 1
        candidate = base.with_name(f"{base.name}-{k}")
    return candidate


def aligner_curves(name: str, model, task: AlignmentTask, pairs, max_k: int, stop: float):
    """Best-so-far WMAE per pair for a model-based aligner; episodes stop once below ``stop`` mm (their
    best-so-far curves stay below every threshold of the table from there on)."""
    from rl.aligners import JacobianAligner, ModelAligner, run_aligner

    aligner = JacobianAligner(model) if name == "LM-Broyden" else ModelAligner(model)
    result = run_aligner(aligner, task, pairs, max_k, stop)
    best = np.minimum.accumulate(result.history, axis=1)
    return aligner.name, best, 1 + np.arange(max_k + 1)


@dataclass(frozen=True)
class Machine:
    """What a benchmark runs on, as plain values (a Ray worker rebuilds it from them)."""

    backend: str
    beamline: str
    surrogate: str | None
    model: str | None
    perturb: str | None
    machine_seed: int
    max_k: int


def build_machine(machine: Machine) -> tuple[AlignmentTask, object, str]:
    """The task (the machine the methods align), the model the model-based aligners use, and its label."""
    backend = make_backend(machine.backend, machine.beamline, machine.surrogate)
    beamline = backend.beamline
    model = load(machine.model) if machine.model else beamline
    label = environment_label(machine.backend, machine.surrogate)
    if machine.perturb:
        if machine.backend != "raytrace":
            raise UsageError("--perturb: the perturbed machine is a traced one (use --backend raytrace)")
        spec = RandomizationSpec.read(machine.perturb)
        backend = PerturbedBackend(beamline, spec, seed=machine.machine_seed)
        label = f"perturbed-{machine.machine_seed}"
    return AlignmentTask(backend, max_steps=machine.max_k), model, label


cached_machine = functools.lru_cache(maxsize=4)(build_machine)
"""A worker's machine, built once per process (only for machines without a random stream)."""


def cell_pairs(name: str, args) -> int:
    """How many of the seed's pairs a method runs (the slow sequential BO methods may run fewer)."""
    return args.slow_pairs if (name in SLOW and args.slow_pairs) else args.pairs


def run_cell(machine: Machine, seed: int, name: str, pairs, n_pairs: int, settings, agent_label: str):
    """One cell: method or agent ``name`` on the pairs of ``seed``; its row label, best-so-far curves,
    measurements per iteration and wall time (s)."""
    # a perturbed machine's readout noise is a random stream: each cell draws it afresh from the machine
    # seed, so that a cell's numbers do not depend on which cells ran before it (here or in a worker)
    task, model, label = build_machine(machine) if machine.perturb else cached_machine(machine)
    started = time.perf_counter()
    if name in METHODS:
        trace = run_method(name, task, pairs[0][:n_pairs], pairs[2][:n_pairs], machine.max_k, seed, settings)
        row, best, measurements = name, trace.best_wmae, trace.measurements
    elif name in ALIGNERS:
        row, best, measurements = aligner_curves(name, model, task, pairs, machine.max_k, min(EPSILONS) / 5)
        if machine.model:
            row += f" [model {Path(machine.model).stem}]"
    else:
        _, best, measurements = agent_curves(name, task, pairs, machine.max_k, label)
        row = agent_label
    return row, best, measurements, time.perf_counter() - started


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    settings = BaselineSettings()
    quick = {"pairs": 4, "seeds": [0], "slow_pairs": 1, "max_k": 10} if args.quick else {}
    for key, default in {"pairs": 500, "seeds": [0, 1, 2], "slow_pairs": None, "max_k": max(MAX_KS)}.items():
        if getattr(args, key) is None:  # --quick fills in only what was not given explicitly
            setattr(args, key, quick.get(key, default))
    if args.quick:
        settings = BaselineSettings(
            de_population=6, ga_population=6, pso_population=6, bo_random_points=100, cma_population=6
        )
    try:
        require_baselines(args.methods, "rl.benchmark")
        machine = Machine(
            args.backend, args.beamline, args.surrogate, args.model, args.perturb, args.machine_seed, args.max_k
        )
        task, model, label = build_machine(machine)  # fresh: the pairs are drawn on a new machine
        beamline = task.backend.beamline
        paper_csv = Path(args.paper_figures) if args.paper_figures else None
        paper = read_paper_figures(paper_csv, args.paper_system or beamline.name)
        if args.paper_system and not paper:  # asked for by name: a typo must not print a table without them
            raise UsageError(f"--paper-system {args.paper_system}: {paper_csv} has no figures for it")
        out = (
            Path(args.out)
            if args.out
            else fresh_folder(Path("runs/benchmark") / f"{beamline.name}_{label}{'_quick' if args.quick else ''}")
        )
        out.mkdir(parents=True, exist_ok=True)
        started = time.perf_counter()
        pairs_by_seed = {seed: evaluation_pairs(task, args.pairs, seed, args.paper_goals) for seed in args.seeds}
        agent_labels = agent_row_labels(args.agents, label, args.pool_training_seeds)
        jobs = [(seed, name) for seed in args.seeds for name in [*args.agents, *args.methods]]
        cells = [
            (machine, seed, name, pairs_by_seed[seed], cell_pairs(name, args), settings, agent_labels.get(name, ""))
            for seed, name in jobs
        ]
        if ray_available(args.workers, args.address):
            print(f"{len(cells)} cells as Ray tasks ({args.address or f'{args.workers} local CPUs'})", flush=True)
            results = map_cells(run_cell, cells, args.workers, args.address)
        else:
            results = [run_cell(*cell) for cell in tqdm(cells, desc=f"benchmark {beamline.name}", unit="run")]
        pooled = set(args.agents) if args.pool_training_seeds else set()
        curves, seconds, episodes = curves_of(cells, results, pooled)
        elapsed = time.perf_counter() - started
    except OpticsTwinError as error:
        return error_exit(error)
    rows = summarise(
        curves,
        [k for k in MAX_KS if k <= args.max_k] or [args.max_k],
        seconds_per_episode={k: seconds[k] / episodes[k] for k in seconds},
    )
    title = f"{beamline.name}, {args.backend}" + (f" ({Path(args.surrogate).name})" if args.surrogate else "")
    if args.paper_goals:
        title += f", the paper's goals (the state box of {Path(args.paper_goals).name})"
    if args.perturb:
        title += f", perturbed by {Path(args.perturb).name} (machine seed {args.machine_seed})"
    command = "python -m rl.benchmark " + shlex.join(argv if argv is not None else sys.argv[1:])
    try:  # each file whole or not at all; a full disk is one line
        atomic_write_rows(out / "table.csv", rows)
        atomic_write_text(out / "table.md", markdown_table(rows, paper, title, args.pool_training_seeds))
        plot_coverage(curves, out / "coverage.png", title)
        atomic_write_text(
            out / "command.txt",
            f"{command}\n# {len(args.seeds)} seeds x {args.pairs} pairs"
            f"{f' (BO and TuRBO on {args.slow_pairs})' if args.slow_pairs else ''}, {elapsed:.0f} s\n",
        )
    except OSError as error:
        return error_exit(UsageError(f"{out}: cannot write the results ({error.strerror}); no file was cut short"))
    print((out / "table.md").read_text())
    print(f"wrote {out}/table.csv, table.md, coverage.png ({elapsed:.0f} s)")
    return 0


if __name__ == "__main__":  # run as rl.benchmark, not __main__: Ray workers import the cells' functions by name
    from rl.benchmark import main as module_main

    sys.exit(module_main())
