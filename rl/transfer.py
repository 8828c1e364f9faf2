"""Sim-to-real, measured so that nothing can leak: agents trained on twins, judged on a machine they never saw.

    python -m rl.transfer prepare --system system1          # split, machine stand-in, calibrated twin
    python -m rl.transfer matrix --system system1 \\
        --agents nominal=checkpoints/agents/system1_paper_recipe_attention.pt \\
        calibrated=runs/transfer-system1-calibrated/best.pt
    python -m rl.transfer matrix --system system1 --quick     # small, for CI
    python -m rl.transfer spread --system system1 --spec beamlines/randomization_narrow.yaml
    python -m rl.transfer machine-twin --system system2     # a traced judge where the MLP is noisier than eps
    python -m rl.transfer matrix --system system2 --machine twin --agents ...

The protocol (docs/sim2real.md). Each ``data/reference/<system>_zemax.npz`` is split once, by a
fixed seed, into a *calibration part* (``--calibration-samples``, 300 by default: what a user would
measure in an hour) and a *machine part* (the rest). The **machine stand-in** is the paper's MLP
fitted to the machine part only (its own held-out error is reported: a judge noisier than epsilon is
no judge); no training and no calibration ever sees the machine part. The **calibrated twin** is the
drawing calibrated on the calibration part only. ``prepare`` writes both
(``checkpoints/surrogates/<system>_machine.pt``, ``beamlines/<system>_calibrated_<N>.yaml``).

``matrix`` evaluates agents (rows: where they trained) in three environments (columns: the nominal
twin, the calibrated twin, the machine stand-in) on the same seeded (initial, target) pairs per
column, and reports per cell: coverage and avg(k) at epsilon 0.05 and 0.1 within max(k) 10 and 50
(the paper's first-hit metric), coverage when the spot must also *stay* within epsilon for three
consecutive readings, and the fraction of episodes that lost the beam (in all ``max(k)`` steps, and before
the first hit at epsilon 0.05, as an operator who stops there would see it, also per step taken). Markdown,
CSV and a plot go to ``results/transfer/<system>/`` (or ``--out``). ``--guard BEAMLINE`` adds, for every
agent, a row of the same agent behind a sensor guard with that beamline as its model
(:class:`rl.aligners.SensorGuard`); with ``--guard-fallback`` the guard, where it would hold the agent still,
takes the model-based aligner's move on the same model instead (rows 'LABEL + guard + model fallback').

``machine-twin`` makes a second, traced machine stand-in, ``beamlines/<system>_machine_twin.yaml``: the
drawing calibrated on the machine part (a seeded tenth of it held out to score it). On system2 the MLP
predicts held-out machine samples to ~0.24 mm, more than epsilon; this twin predicts most of them to
~0.01 mm (its held-out error is printed and written into the file). ``matrix --machine twin`` judges on
it instead of the MLP. It shares the calibrated twin's model form, so it measures what 300 samples
leave unknown of the machine's numbers, not what the drawing's physics lacks; say which judge a figure had.

``spread`` sizes a randomisation spec before training on it: how far its machines move the spot from
the calibrated twin's, beside the twin's residual on the calibration part (never the machine part).
"""

from __future__ import annotations

import functools
import hashlib
import shlex
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from optics_twin import cli
from optics_twin.backends import RaytraceBackend, SurrogateBackend
from optics_twin.beamline import Beamline, load
from optics_twin.checkpoint_io import atomic_write, atomic_write_rows, atomic_write_text
from optics_twin.errors import OpticsTwinError, UsageError, error_exit
from optics_twin.reference import Dataset, read_dataset
from optics_twin.schema import BeamlineError
from rl.aligners.base import Aligner, run_aligner
from rl.aligners.guard import check_guard_options, guarded
from rl.aligners.policy import PolicyAligner, PolicyView
from rl.checkpoints import load_agent
from rl.env import AlignmentTask
from rl.evaluate import evaluation_pairs
from rl.parallel import map_cells, ray_available

SPLIT_SEED = 20261214
EPSILONS = (0.05, 0.1)
MAX_KS = (10, 50)
HOLD = 3  # readings in a row within epsilon for "held"
REFERENCE = Path("data/reference")  # committed with the repository (its README); commands run from its root


def split_indices(n: int, calibration_samples: int, seed: int = SPLIT_SEED) -> tuple[np.ndarray, np.ndarray]:
    """The one split: (calibration part, machine part) indices, disjoint, covering all ``n`` samples."""
    if not 0 < calibration_samples < n:
        raise UsageError(f"--calibration-samples {calibration_samples}: must be between 1 and {n - 1}")
    order = np.random.default_rng(seed).permutation(n)
    return np.sort(order[:calibration_samples]), np.sort(order[calibration_samples:])


def subset(data: Dataset, rows: np.ndarray, label: str) -> Dataset:
    digest = hashlib.sha256(data.sha256.encode() + rows.tobytes()).hexdigest()
    return Dataset(
        f"{data.path} [{label}]", digest, data.convention, data.dofs[rows], data.states[rows], data.valid[rows]
    )


@dataclass
class Paths:
    system: str
    calibration_samples: int

    @property
    def beamline(self) -> Path:
        return Path("beamlines") / f"{self.system}.yaml"

    @property
    def calibrated(self) -> Path:
        return Path("beamlines") / f"{self.system}_calibrated_{self.calibration_samples}.yaml"

    @property
    def machine(self) -> Path:
        return Path("checkpoints") / "surrogates" / f"{self.system}_machine.pt"

    @property
    def machine_twin(self) -> Path:
        return Path("beamlines") / f"{self.system}_machine_twin.yaml"

    @property
    def data(self) -> Path:
        return REFERENCE / f"{self.system}_zemax.npz"


def split_parts(paths: Paths) -> tuple[Beamline, Dataset, Dataset]:
    """The drawing, and the one split's calibration and machine parts of its reference data."""
    beamline = load(paths.beamline)
    data = read_dataset(paths.data, beamline)
    calibration_rows, machine_rows = split_indices(len(data.dofs), paths.calibration_samples)
    return (
        beamline,
        subset(data, calibration_rows, f"calibration part of split {SPLIT_SEED}"),
        subset(data, machine_rows, f"machine part of split {SPLIT_SEED}"),
    )


def prepare(paths: Paths, seed: int = 0, quick: bool = False) -> dict:
    """Split the reference data, fit the machine stand-in on the machine part and calibrate the drawing on
    the calibration part; write both and return what was measured."""
    from optics_twin.calibrate import FitSettings, calibrate, save
    from optics_twin.checkpoint_io import save_checkpoint
    from optics_twin.surrogate import FitConfig
    from optics_twin.surrogate import fit as fit_surrogate

    beamline, part, machine = split_parts(paths)
    config = FitConfig(seed=seed, epochs=50 if quick else 1000)
    source = {"kind": "data", "path": machine.path, "sha256": machine.sha256, "samples": len(machine.dofs)}
    checkpoint = fit_surrogate(machine.dofs, machine.states, machine.valid, beamline, config, source)
    save_checkpoint(paths.machine, checkpoint)
    settings = FitSettings(seed=seed, iterations=6 if quick else 40, restarts=0 if quick else 3)
    result = calibrate(beamline, part, holdout=0.0, seed=seed, settings=settings, show_progress=not quick)
    save(result, paths.calibrated)
    return {"machine_heldout_wmae": checkpoint["report"]["wmae_mean"], "machine_report": checkpoint["report"]}


def prepare_machine_twin(paths: Paths, seed: int = 0, quick: bool = False) -> dict:
    """Calibrate the drawing on the machine part (a seeded tenth held out) and write it as a traced
    machine stand-in; return its held-out error summary (mm)."""
    from optics_twin.calibrate import FitSettings, calibrate, save

    beamline, _, machine = split_parts(paths)
    settings = FitSettings(seed=seed, iterations=6 if quick else 40, restarts=0 if quick else 3)
    command = f"python -m rl.transfer machine-twin --system {paths.system}"
    result = calibrate(
        beamline,
        machine,
        holdout=0.1,
        max_samples=200 if quick else None,
        seed=seed,
        settings=settings,
        show_progress=not quick,
        command=command,
    )
    save(result, paths.machine_twin)
    return result.report["held_out"]


def judges_report(paths: Paths, limit: int | None = None) -> list[dict]:
    """How well each environment predicts machine samples it never saw (mm): the drawing and the calibrated
    twin on the whole machine part, the MLP stand-in on its own held-out rows, the machine twin on its held-out
    tenth (``limit``: only the first rows of each, for quick checks). A judge whose error is near epsilon
    cannot tell an agent that reached epsilon from one that did not."""
    from optics_twin.calibrate import training_rows
    from optics_twin.calibrate.errors import error_summary
    from optics_twin.surrogate import load as load_surrogate

    nominal, _, machine = split_parts(paths)
    everything = (machine.dofs, machine.states, machine.valid)
    judged: list[tuple] = [
        ("drawing", paths.beamline, RaytraceBackend(nominal), everything, "the machine part"),
        ("calibrated twin", paths.calibrated, RaytraceBackend(load(paths.calibrated)), everything, "the machine part"),
    ]
    mlp_rows = None
    if paths.machine.is_file():
        held = load_surrogate(paths.machine).checkpoint["heldout"]
        mlp_rows = (np.asarray(held["dofs"], float), np.asarray(held["states"], float), np.asarray(held["valid"], bool))
        mlp = SurrogateBackend(nominal, paths.machine)
        judged.append(("machine stand-in (MLP)", paths.machine, mlp, mlp_rows, "its held-out rows"))
    if paths.machine_twin.is_file():
        twin = load(paths.machine_twin)
        _, held_rows = training_rows(twin, machine)
        rows = (machine.dofs[held_rows], machine.states[held_rows], machine.valid[held_rows])
        same = mlp_rows is not None and np.array_equal(mlp_rows[0], rows[0])
        which = "the MLP's held-out rows" if same else "its held-out tenth"
        judged.append(("machine stand-in (twin)", paths.machine_twin, RaytraceBackend(twin), rows, which))
    out = []
    for name, path, backend, (dofs, states, valid), which in judged:
        dofs, states, valid = dofs[:limit], states[:limit], valid[:limit]
        predicted, predicted_valid = backend.state(dofs)
        summary = error_summary(predicted, predicted_valid, states, valid)
        out.append({"model": name, "file": str(path), "rows": which, **summary})
    return out


def judges_markdown(rows: list[dict], system: str) -> str:
    lines = [
        f"| {system} model | scored on | samples | mean WMAE (mm) | median | within 0.05 | within 0.1 "
        "| beam arrival agrees |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['model']} (`{r['file']}`) | {r['rows']} | {r['scored']} | {r['wmae_mean']:.4f} | "
            f"{r['wmae_median']:.4f} | {100 * r['within']['0.05']:.1f} % | {100 * r['within']['0.1']:.1f} % | "
            f"{100 * r['beam_arrival_agreement']:.1f} % |"
        )
    return "\n".join(lines)


def calibration_part(paths: Paths) -> Dataset:
    """The calibration part of the one split: the only samples a calibration or a spec may look at."""
    return split_parts(paths)[1]


def spread_report(paths: Paths, spec_path: str, samples: int, seed: int) -> dict:
    """WMAE figures (mm): the spec's spread around the calibrated twin, and the twin's residual on the
    calibration part, so that a spec can be sized from what calibration left (docs/sim2real.md)."""
    from optics_twin.calibrate.errors import wmae
    from optics_twin.randomize import RandomizationSpec, spot_spread

    twin = load(paths.calibrated)
    spread = spot_spread(twin, RandomizationSpec.read(spec_path), samples, seed)
    if not len(spread):
        raise BeamlineError(f"{spec_path}: no random configuration of {paths.calibrated} saw the beam; raise --samples")
    part = calibration_part(paths)
    predicted, valid = RaytraceBackend(twin).state(part.dofs)
    both = valid & part.valid
    residual = wmae(predicted[both], part.states[both])
    return {"spread": _quantiles(spread), "residual": _quantiles(residual), "samples": (len(spread), len(residual))}


def _quantiles(values: np.ndarray) -> dict:
    return {"median": float(np.median(values)), "mean": float(values.mean()), "p90": float(np.quantile(values, 0.9))}


def refit_twin_size_readout(paths: Paths) -> dict:
    """Refit the calibrated twin's empirical size readout on the calibration part (its geometry kept)."""
    from optics_twin.calibrate import refit_size_readout, save

    part = calibration_part(paths)
    raw, _ = refit_size_readout(
        load(paths.calibrated), part, f"python -m rl.transfer size-readout --system {paths.system}"
    )
    save(raw, paths.calibrated)
    return raw["calibration"]["size_readout"]


@dataclass
class Column:
    name: str
    task: AlignmentTask


def columns(paths: Paths, max_k: int, machine_kind: str = "mlp") -> list[Column]:
    """The three environments; ``machine_kind`` 'mlp' (the paper's MLP) or 'twin' (the machine-part twin)."""
    nominal = load(paths.beamline)
    calibrated = load(paths.calibrated)
    if machine_kind == "twin":
        traced = RaytraceBackend(load(paths.machine_twin))
        machine = Column("machine stand-in (twin)", AlignmentTask(traced, max_steps=max_k))
    else:  # a camera sees no spot off its sensor
        backend = SurrogateBackend(nominal, paths.machine, sensor_limits=True)
        machine = Column("machine stand-in", AlignmentTask(backend, max_steps=max_k))
    return [
        Column("nominal twin", AlignmentTask(RaytraceBackend(nominal), max_steps=max_k)),
        Column("calibrated twin", AlignmentTask(RaytraceBackend(calibrated), max_steps=max_k)),
        machine,
    ]


def cell_metrics(history: np.ndarray, lost: np.ndarray) -> dict:
    """Paper metrics (first hit), 'held' coverage and beam loss from WMAE histories (n, K + 1)."""
    out = {"beam_lost": float(lost.mean())}
    for eps in EPSILONS:
        within = history <= eps
        # episodes of max_k steps say nothing of a larger budget; shorter than all of them, score their own
        for k in [k for k in MAX_KS if k < history.shape[1]] or [history.shape[1] - 1]:
            reached = within[:, : k + 1]
            hit = reached.any(1)
            first = np.where(hit, reached.argmax(1), k)
            run = np.ones_like(within[:, : k + 1], dtype=int)
            for shift in range(1, HOLD):
                shifted = np.zeros_like(within[:, : k + 1])
                shifted[:, : k + 1 - shift] = within[:, shift : k + 1]
                run &= shifted
            held = (within[:, : k + 1] & run.astype(bool)).any(1)
            out[f"coverage_eps{eps}_k{k}"] = float(hit.mean())
            out[f"avg_k_eps{eps}_k{k}"] = float(first.mean())
            out[f"held_eps{eps}_k{k}"] = float(held.mean())
            out |= _loss_before_stop(history[:, : k + 1], hit, first, eps, k)
    return out


def _loss_before_stop(history: np.ndarray, hit, first, eps: float, k: int) -> dict:
    """Beam loss of an operator who stops at the first reading within ``eps`` (mm) or after ``k`` steps:
    the fraction of episodes that lost the beam before stopping, and of the steps taken that lost it.
    (The matrix's episodes run on after a hit; a loss after it is one such an operator never sees.)"""
    gone = ~np.isfinite(history)  # a lost beam reads inf from the step that lost it on
    lost_at = np.where(gone.any(1), gone.argmax(1), k + 1)
    before = gone.any(1) & ~hit  # a hit always comes before the loss: a lost beam never reads within eps
    steps = np.where(before, lost_at, first)  # an episode that never hit ran all k steps (first == k)
    return {
        f"lost_before_eps{eps}_k{k}": float(before.mean()),
        f"lost_per_step_eps{eps}_k{k}": float(before.sum() / max(1, steps.sum())),
    }


def evaluate_agent(
    checkpoint: str, column: Column, pairs, max_k: int, guard: Beamline | None = None, fallback: bool = False
) -> dict:
    """The agent's cell; with ``guard``, its moves pass a sensor guard with that model (rl.aligners.guard),
    with ``fallback`` one that falls back on the model-based aligner where it would hold the agent still."""
    agent, saved = load_agent(checkpoint)
    if saved["dof_names"] != column.task.backend.beamline.dof_names:
        raise BeamlineError(f"{checkpoint}: its DOFs are not {column.name}'s")
    aligner: Aligner = PolicyAligner(agent, PolicyView.of(saved["config"]))
    if guard is not None:
        aligner = guarded(aligner, guard, fallback=fallback)
    with torch.no_grad():
        result = run_aligner(aligner, column.task, pairs, max_k, 1e-12)
    return cell_metrics(result.history, result.lost)


def evaluate_model(model_path: str, column: Column, pairs, max_k: int) -> dict:
    """The model-based aligner (rl.aligners.ModelAligner) with the beamline at ``model_path`` as its model."""
    from rl.aligners.base import run_aligner
    from rl.aligners.model_based import ModelAligner

    model = load(model_path)
    if model.dof_names != column.task.backend.beamline.dof_names:
        raise BeamlineError(f"{model_path}: its DOFs are not {column.name}'s")
    result = run_aligner(ModelAligner(model), column.task, pairs, max_k, 1e-12)
    return cell_metrics(result.history, result.lost)


def budgets(row: dict) -> list[int]:
    """The max(k) budgets a row was scored at (those within its episodes' length)."""
    return sorted({int(k.rsplit("_k", 1)[1]) for k in row if k.startswith("coverage_eps")})


def markdown(rows: list[dict], system: str, pairs: int, seeds: list[int]) -> str:
    first, *more = budgets(rows[0])
    lines = [
        f"### {system}: where the agent trained (rows) against where it is evaluated (columns)",
        "",
        f"{pairs} seeded (initial, target) pairs per column and seed, seeds {seeds}; each cell: coverage / avg(k) "
        f"at epsilon 0.05 and 0.1 within max(k) {first} (the paper's first-hit metric)"
        + "".join(f", then within {k}" for k in more)
        + f", then 'held' (within epsilon for {HOLD} consecutive readings, max(k) {first}) and the beam-lost "
        f"fraction in all {max([first, *more])} steps (in brackets: the episodes that lost it before their first "
        f"reading within epsilon 0.05 in max(k) {first}, where an operator would stop, and that per step taken).",
        "",
    ]
    environments = list(dict.fromkeys(r["environment"] for r in rows))
    lines += ["| trained on | " + " | ".join(environments) + " |", "|---|" + "---|" * len(environments)]
    for agent in dict.fromkeys(r["agent"] for r in rows):
        cells = []
        for env in environments:
            r = next(x for x in rows if x["agent"] == agent and x["environment"] == env)
            cells.append(
                f"eps 0.05: **{r[f'coverage_eps0.05_k{first}']:.3f}** / {r[f'avg_k_eps0.05_k{first}']:.2f}, "
                f"eps 0.1: **{r[f'coverage_eps0.1_k{first}']:.3f}** / {r[f'avg_k_eps0.1_k{first}']:.2f}<br>"
                + "".join(
                    f"k {k}: {r[f'coverage_eps0.05_k{k}']:.3f}, {r[f'coverage_eps0.1_k{k}']:.3f}<br>" for k in more
                )
                + f"held: {r[f'held_eps0.05_k{first}']:.3f}, {r[f'held_eps0.1_k{first}']:.3f}; "
                f"lost {100 * r['beam_lost']:.1f} %"
                + (
                    f" (before a hit at eps 0.05: {100 * r[f'lost_before_eps0.05_k{first}']:.1f} %, "
                    f"{100 * r[f'lost_per_step_eps0.05_k{first}']:.2f} % of steps)"
                    if f"lost_before_eps0.05_k{first}" in r
                    else ""
                )
            )
        lines.append(f"| {agent} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(rows: list[dict], path: Path, system: str) -> None:
    from matplotlib.figure import Figure

    environments = list(dict.fromkeys(r["environment"] for r in rows))
    agents = list(dict.fromkeys(r["agent"] for r in rows))
    legend_rows = (len(agents) + 2) // 3
    fig = Figure(figsize=(10, 3.6 + 0.22 * legend_rows))
    axes = fig.subplots(1, len(EPSILONS), sharey=True)
    width = 0.8 / len(agents)
    first = budgets(rows[0])[0]
    for ax, eps in zip(axes, EPSILONS, strict=True):
        for j, agent in enumerate(agents):
            values = [
                next(r for r in rows if r["agent"] == agent and r["environment"] == e)[f"coverage_eps{eps}_k{first}"]
                for e in environments
            ]
            ax.bar(np.arange(len(environments)) + j * width, values, width, label=agent)
        ax.set_xticks(np.arange(len(environments)) + 0.4 - width / 2, environments)
        ax.set_title(f"{system}: coverage, epsilon {eps} mm, max(k) {first}")
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3, axis="y")
    axes[0].set_ylabel("coverage")
    handles, labels = axes[0].get_legend_handles_labels()  # below the panels, where it hides no bar
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=7, title="trained on", title_fontsize=8)
    fig.tight_layout(rect=(0, 0.05 + 0.045 * legend_rows, 1, 1))
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=120))  # whole or not at all


def build_parser() -> cli.Parser:
    """The command-line parser, one subcommand each (also used by the docs tests to check every documented
    command): the options a subcommand takes are its own (``python -m rl.transfer matrix --help``)."""
    parser = cli.Parser(prog="python -m rl.transfer", description=__doc__.split("\n\n")[0])
    common = cli.Parser(add_help=False)
    common.add_argument("--system", choices=["system1", "system2"], default="system1", help="which beamline")
    common.add_argument("--calibration-samples", type=cli.at_least(10), default=300, help="samples a user measures")
    quick = cli.Parser(add_help=False)
    quick.add_argument("--quick", action="store_true", help="tiny settings for CI")
    seed = cli.Parser(add_help=False)
    seed.add_argument("--seed", type=cli.seed, default=0, help="seed of the fits (prepare) or of the draws (spread)")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, what: str, *parents: cli.Parser) -> cli.Parser:
        return commands.add_parser(name, help=what, description=what, parents=[common, *parents])

    command("prepare", "make the machine stand-in (MLP) and the calibrated twin", quick, seed)
    command("machine-twin", "make a traced machine stand-in: the drawing calibrated on the machine part", quick, seed)
    command("size-readout", "refit only the twin's size readout, on the calibration part")
    command("judges", "score every environment on machine samples it never saw", quick)
    spread = command("spread", "size a randomisation spec against the twin's residual", seed)
    spread.add_argument("--spec", default="beamlines/randomization_narrow.yaml", help="randomisation spec")
    spread.add_argument("--samples", type=cli.positive_int, default=400, help="random configurations")
    matrix = command("matrix", "evaluate agents and model-based aligners in every environment", quick)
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


@functools.lru_cache(maxsize=4)
def cached_columns(system: str, calibration_samples: int, max_k: int, machine_kind: str) -> list[Column]:
    """A worker's environments, built once per process."""
    return columns(Paths(system, calibration_samples), max_k, machine_kind)


def matrix_cell(setting: tuple, column_index: int, seed: int, pairs, label: str, path: str, kind: str, guard, fallback):
    """One cell of the matrix, from plain values (a Ray worker rebuilds the environments, once per process):
    the agent at ``path`` (``kind`` "agent", with a sensor guard of the beamline ``guard`` where given) or
    the model-based aligner with the beamline at ``path`` as its model (``kind`` "model")."""
    max_k = setting[2]
    column = cached_columns(*setting)[column_index]
    if kind == "model":
        metrics = evaluate_model(path, column, pairs, max_k)
    else:
        metrics = evaluate_agent(path, column, pairs, max_k, load(guard) if guard else None, fallback)
    return {"agent": label, "environment": column.name, "seed": seed, **metrics}


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    paths = Paths(args.system, args.calibration_samples)
    started = time.perf_counter()
    try:
        if args.command in ("prepare", "machine-twin") and not paths.data.is_file():
            raise BeamlineError(f"{paths.data}: the reference data is not there (run from the repository root)")
        if args.command in ("prepare", "machine-twin") and args.quick:
            targets = [paths.machine, paths.calibrated] if args.command == "prepare" else [paths.machine_twin]
            shipped = [t for t in targets if Path(t).is_file()]
            if shipped:
                raise UsageError(
                    f"{args.command} --quick would replace {', '.join(map(str, shipped))} with quick fits: "
                    "it is a check of the code, for a copy of the repository"
                )
        if args.command == "prepare":
            report = prepare(paths, args.seed, args.quick)
            print(
                f"machine stand-in {paths.machine}: held-out WMAE on machine samples "
                f"{report['machine_heldout_wmae']:.4f} mm"
            )
            print(f"calibrated twin {paths.calibrated} (on the {args.calibration_samples}-sample calibration part)")
            print(f"wrote {paths.machine} and {paths.calibrated}")
            return 0
        if args.command == "machine-twin":
            held = prepare_machine_twin(paths, args.seed, args.quick)
            print(
                f"machine stand-in {paths.machine_twin}: held-out WMAE on machine samples mean "
                f"{held['wmae_mean']:.4f} mm, median {held['wmae_median']:.4f} mm"
            )
            print(f"wrote {paths.machine_twin}")
            return 0
        if args.command == "judges":
            _need_data_and_twin(paths)
            print(judges_markdown(judges_report(paths, 40 if args.quick else None), args.system))
            return 0
        if args.command == "size-readout":
            _need_data_and_twin(paths)
            fitted = refit_twin_size_readout(paths)
            residual = fitted["mean_abs_size_residual_mm"]
            print(
                f"{paths.calibrated}: size readout refitted on {fitted['samples']} calibration samples; mean |size "
                f"residual| {residual['before']:.4f} -> {residual['after']:.4f} mm"
            )
            print(f"wrote {paths.calibrated}")
            return 0
        if args.command == "spread":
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
        machine_file, maker = (
            (paths.machine_twin, "machine-twin") if args.machine == "twin" else (paths.machine, "prepare")
        )
        for needed in (paths.calibrated, machine_file):
            if not needed.is_file():
                raise BeamlineError(
                    f"{needed}: not there; make it with: python -m rl.transfer {maker} --system {args.system}"
                )
        agents = dict(item.split("=", 1) for item in args.agents) if args.agents else {}
        if any(not Path(p).is_file() for p in agents.values()):
            raise UsageError(f"--agents: no such checkpoint among {list(agents.values())}")
        models = dict(item.split("=", 1) for item in args.models) if args.models else {}
        if any(not Path(p).is_file() for p in models.values()):
            raise UsageError(f"--models: no such beamline among {list(models.values())}")
        if args.guard and not Path(args.guard).is_file():
            raise UsageError(f"--guard {args.guard}: no such beamline file")
        check_guard_options(args.guard, args.guard_fallback)
        guard_label = " + guard + model fallback" if args.guard_fallback else " + guard"
        pairs_n = 8 if args.quick else args.pairs
        setting = (args.system, args.calibration_samples, args.max_k, args.machine)
        environments = columns(paths, args.max_k, args.machine)
        dof_names = environments[0].task.backend.beamline.dof_names
        for checkpoint in agents.values():  # every input checked here, before any cell runs (in a worker or not)
            if load_agent(checkpoint)[1]["dof_names"] != dof_names:
                raise BeamlineError(f"{checkpoint}: its DOFs are not {args.system}'s")
        for model in models.values():
            if load(model).dof_names != dof_names:
                raise BeamlineError(f"{model}: its DOFs are not {args.system}'s")
        if args.guard:
            load(args.guard)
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
        if ray_available(args.workers, args.address):
            print(f"{len(cells)} cells as Ray tasks ({args.address or f'{args.workers} local CPUs'})", flush=True)
        rows = average_seeds(map_cells(matrix_cell, cells, args.workers, args.address))
    except OpticsTwinError as error:
        return error_exit(error)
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
        return error_exit(UsageError(f"{out}: cannot write the results ({error.strerror}); no file was cut short"))
    print(f"wrote {out}/" + ("matrix.csv, matrix.md, matrix.png, " if rows else "") + "command.txt")
    return 0


def _need_data_and_twin(paths: Paths) -> None:
    if not paths.data.is_file() or not paths.calibrated.is_file():
        raise BeamlineError(f"{paths.data} and {paths.calibrated} are both needed (make the twin with prepare)")


def average_seeds(rows: list[dict]) -> list[dict]:
    """One row per (agent, environment): the mean over seeds of every metric."""
    merged: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        merged.setdefault((r["agent"], r["environment"]), []).append(r)
    out = []
    for (agent, env), group in merged.items():
        keys = [k for k in group[0] if k not in ("agent", "environment", "seed")]
        out.append(
            {
                "agent": agent,
                "environment": env,
                "seeds": len(group),
                **{k: float(np.mean([g[k] for g in group])) for k in keys},
            }
        )
    return out


if __name__ == "__main__":  # run as rl.transfer, not __main__: Ray workers import the cells' functions by name
    from rl.transfer import main as module_main

    sys.exit(module_main())
