"""Evaluate a trained agent with the paper's metrics: coverage and avg(k).

    python -m rl.evaluate CHECKPOINT --episodes 500 --epsilon 0.05 --max-steps 10 --seed 0
    python -m rl.evaluate CHECKPOINT --backend raytrace          # a surrogate-trained policy on the tracer
    python -m rl.evaluate CHECKPOINT --json --out episodes.csv

A fixed, seeded set of ``--episodes`` (initial configuration, target state) pairs is drawn exactly as
the environment's reset draws them (both with the beam on the sensor; the pairs rl.benchmark and rl.sweep
score at that seed); an agent trained on the paper's goals (``rl.train --paper-goals``) gets targets drawn
so, and one trained with ``--travel`` moves with it. All episodes run together as one
batch: at every step the deterministic policy (no exploration noise) moves all DOFs, one batched
backend call gives the new states. An episode succeeds at the first step k <= max-steps whose WMAE to
the target is <= epsilon (k = 0 if the initial state already is); losing the beam ends it unsuccessfully.

* coverage: the fraction of episodes that succeed;
* avg(k): the mean number of steps, counting ``max-steps`` for an episode that does not succeed.

Per-episode results (success, steps, final WMAE in mm, beam lost) go to ``--out`` (CSV).
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np
import torch

from optics_twin import cli
from optics_twin.backends import make_backend
from optics_twin.beamline import load as load_beamline
from optics_twin.checkpoint_io import atomic_write
from optics_twin.errors import CheckpointError, DataError, OpticsTwinError, UsageError, error_exit
from optics_twin.npz import load_arrays
from rl.align import state_argument
from rl.aligners.base import Aligner, EpisodeResult, run_aligner
from rl.aligners.guard import guarded
from rl.aligners.policy import PolicyAligner, PolicyView
from rl.baselines import coverage_and_avg_k
from rl.env import AlignmentTask, box_goals
from rl.tolerance import Tolerance

EvaluationResult = EpisodeResult  # the name the rest of the code and the tests know


def environment_label(backend: str, surrogate: str | None) -> str:
    """Which environment a run used: ``raytrace`` or the surrogate checkpoint's file stem."""
    return Path(surrogate).stem if backend == "surrogate" and surrogate else backend


def evaluation_pairs(task: AlignmentTask, episodes: int, seed: int, paper_goals_from: str | Path | None = None):
    """The fixed set of (initial DOFs, initial states, target states) for a seed; with ``paper_goals_from`` (a
    dataset, NPZ) the targets drawn as the paper's code draws its goals (:func:`paper_goals`), the starts kept."""
    pairs = task.initial(np.random.default_rng(seed), episodes, None)
    if paper_goals_from is None:
        return pairs
    return (*pairs[:2], paper_goals(task, paper_goals_from, episodes, seed))


PAPER_GOALS_STREAM = 7  # the goals' own stream of a pair seed: the initial configurations stay those of the seed


def paper_goal_box(task: AlignmentTask, reference: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """The box [min, max] (mm) of a dataset's spot states, where the paper's code draws its goals: ``a`` and
    ``b`` from 0 where its lost rows' zeros are in it. Many such goals are no spot any configuration makes
    (benchmarks/paper_goals.py measures how many)."""
    states = np.asarray(load_arrays(reference, ("state",))["state"], float)
    if states.ndim != 2 or states.shape[1] != 4 or len(states) < 2 or not np.isfinite(states).all():
        raise DataError(f"{reference}: 'state' must be finite (n, 4) spot states [cx, cy, a, b] in mm, n >= 2")
    low, high = states.min(0), states.max(0)
    if (low < task.state_low).any() or (high > task.state_high).any():
        raise DataError(f"{reference}: its states reach past {task.backend.beamline.path}'s sensor")
    return low, high


def paper_goals(task: AlignmentTask, reference: str | Path, episodes: int, seed: int) -> np.ndarray:
    """A seed's targets (episodes, 4) mm drawn as the paper's code draws its goals (:func:`rl.env.box_goals`
    in :func:`paper_goal_box`), from their own stream of the seed."""
    rng = np.random.default_rng((seed, PAPER_GOALS_STREAM))
    return box_goals(rng, *paper_goal_box(task, reference), episodes)


def run_episodes(agent, task: AlignmentTask, pairs, max_steps: int, epsilon: float, view=False):
    """Run the agent's deterministic policy on every pair at once (see :func:`rl.aligners.run_aligner`);
    ``view`` is its :class:`~rl.aligners.policy.PolicyView` (or the old ``observe_dofs`` flag)."""
    return run_aligner(PolicyAligner(agent, view), task, pairs, max_steps, epsilon)


def write_episodes(path: str | Path, result: EvaluationResult) -> None:
    """The per-episode CSV, written atomically (a full disk leaves no file cut mid-number)."""

    def write(tmp):
        with open(tmp, "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(["episode", "success", "steps", "final_wmae_mm", "beam_lost"])
            for i in range(len(result.success)):
                writer.writerow(
                    [
                        i,
                        int(result.success[i]),
                        int(result.steps[i]),
                        f"{result.final_wmae[i]:.6f}",
                        int(result.lost[i]),
                    ]
                )

    atomic_write(path, write)


HELD_OUT_EPSILONS = (0.1, 0.05)


def sample_sd(values) -> float:
    """The spread over seeds every table prints: the sample standard deviation (ddof 1; NaN for one value)."""
    values = np.asarray(values, float)
    return float(values.std(ddof=1)) if len(values) > 1 else float("nan")


def score_checkpoints(
    checkpoints: list[str],
    pair_seeds: list[int],
    pairs: int,
    max_steps: int,
    guard: str | None = None,
    fallback: bool = False,
    workers: int | None = None,
    address: str | None = None,
) -> tuple[list[dict], str]:
    """Held-out figures of agent checkpoints: one row per checkpoint and pair seed (coverage and avg(k) at
    each epsilon of :data:`HELD_OUT_EPSILONS`, and beam lost), and the beamline's name. With ``guard`` (a
    beamline YAML), every policy's moves pass a sensor guard with that model (rl.aligners.guard), as
    ``rl.transfer matrix --guard`` does; ``fallback``: one that falls back on the model-based aligner where
    it would hold the policy still. ``workers`` / ``address``: the cells (checkpoint x pair seed) as Ray
    tasks (:func:`rl.parallel.map_cells`), the same rows as serially. Checkpoints trained on the paper's goals
    (``rl.train --paper-goals``) are scored on targets drawn so (:func:`paper_goals`)."""
    from rl.checkpoints import load_agent
    from rl.parallel import map_cells

    loaded = [load_agent(path) for path in checkpoints]  # every file checked here, before any cell runs
    hashes = {saved["beamline_sha256"] for _, saved in loaded}
    if len(hashes) > 1:
        raise CheckpointError(f"{checkpoints}: the checkpoints were trained on different beamlines")
    config = loaded[0][1]["config"]
    machine = (config["backend"], config["beamline"], config.get("surrogate"))
    task = AlignmentTask(make_backend(*machine))
    goals = {saved["config"].get("paper_goals") for _, saved in loaded}  # agents trained on the paper's goals
    if len(goals) > 1:
        raise CheckpointError(f"{checkpoints}: some were trained on the paper's goals (--paper-goals), some not")
    reference = goals.pop()  # the targets drawn as the checkpoints' were in training
    if guard:
        load_beamline(guard)
    cells = [
        (machine, path, seed, evaluation_pairs(task, pairs, seed, reference), max_steps, guard, fallback)
        for seed in pair_seeds
        for path in checkpoints
    ]
    return map_cells(score_cell, cells, workers, address), task.backend.beamline.name


def score_cell(machine: tuple, path: str, seed: int, episodes, max_steps: int, guard: str | None, fallback: bool):
    """One checkpoint on one pair seed's episodes (see :func:`score_checkpoints`), from plain values."""
    from rl.checkpoints import load_agent, trained_travel

    agent, saved = load_agent(path)
    task = AlignmentTask(make_backend(*machine), travel=trained_travel(saved))
    aligner: Aligner = PolicyAligner(agent, PolicyView.of(saved["config"]))
    if guard:
        aligner = guarded(aligner, load_beamline(guard), fallback=fallback)
    with torch.no_grad():
        result = run_aligner(aligner, task, episodes, max_steps, 0.0)
    row = {"checkpoint": path, "kind": saved["agent_kind"], "pair_seed": seed}
    for eps in HELD_OUT_EPSILONS:  # one run without an early stop scores both: an episode ends at its first hit
        coverage, avg_k, _ = coverage_and_avg_k(result.history, eps, max_steps)
        hit = result.history.min(axis=1) <= eps
        row[f"coverage_{eps}"], row[f"avg_k_{eps}"] = coverage, avg_k
        row[f"beam_lost_{eps}"] = float((result.lost & ~hit).mean())  # lost before the episode's end
    return row


def build_parser() -> cli.Parser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = cli.Parser(prog="python -m rl.evaluate", description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", help="agent checkpoint (.pt)")
    parser.add_argument("--episodes", type=cli.positive_int, default=500, help="number of (initial, target) pairs")
    parser.add_argument("--epsilon", type=cli.positive_float, default=0.05, help="success threshold on WMAE, mm")
    parser.add_argument(
        "--tolerance",
        type=Tolerance.parse,
        help="also required: a bound on each quantity (as rl.align's --tolerance: cx=0.002,a=10%%,...)",
    )
    parser.add_argument("--max-steps", type=cli.positive_int, default=10, help="steps allowed per episode")
    parser.add_argument("--seed", type=cli.seed, default=0, help="seed of the (initial, target) pairs")
    parser.add_argument("--beamline", help="beamline YAML (default: the checkpoint's); must have the same physics")
    parser.add_argument("--backend", choices=["raytrace", "surrogate"], help="default: the checkpoint's")
    parser.add_argument("--surrogate", help="surrogate checkpoint for --backend surrogate")
    parser.add_argument(
        "--out",
        type=cli.output_file_of(".csv"),
        help="per-episode CSV (default: next to the checkpoint, in runs/evaluate/ for a shipped one)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--target", type=state_argument, help="one target state cx,cy,a,b (mm) for every episode (default: drawn)"
    )
    parser.add_argument(
        "--paper-goals",
        type=cli.existing_file,
        help="draw the targets as the paper's code draws its goals, in this dataset's state box (NPZ; default: the "
        "checkpoint's, for an agent trained with rl.train --paper-goals; else the spot of a configuration)",
    )
    parser.add_argument(
        "--allow-other-beamline",
        action="store_true",
        help="evaluate on a beamline whose physics differs from the checkpoint's (same DOFs): a warning, not an error",
    )
    parser.add_argument("--device", type=cli.device, default="cpu", help="torch device of the policy and backend")
    return parser


def default_episodes_file(checkpoint: Path, suffix: str) -> Path:
    """Next to a run's checkpoint; for a shipped one (under the repository's checkpoints/), in runs/evaluate/,
    so that evaluating it leaves the committed folder as it was."""
    shipped = Path(__file__).resolve().parents[1] / "checkpoints"
    if checkpoint.resolve().is_relative_to(shipped):
        folder = Path("runs/evaluate")
        folder.mkdir(parents=True, exist_ok=True)
        return folder / checkpoint.with_suffix(suffix).name
    return checkpoint.with_suffix(suffix)


def main(argv: list[str] | None = None) -> int:
    from rl.checkpoints import check_agent_beamline, load_agent, saved_path, trained_travel

    args = build_parser().parse_args(argv)
    try:
        agent, saved = load_agent(args.checkpoint, device=args.device)
        config = saved["config"]
        backend_name = args.backend or config["backend"]
        surrogate = args.surrogate or (config.get("surrogate") if backend_name == config["backend"] else None)
        if not args.surrogate:
            surrogate = saved_path(surrogate, args.checkpoint, "surrogate")
        beamline = args.beamline or saved_path(config["beamline"], args.checkpoint, "beamline")
        backend = make_backend(backend_name, str(beamline), surrogate)
        check_agent_beamline(backend.beamline, saved, args.checkpoint, args.allow_other_beamline)
        task = AlignmentTask(
            backend, args.epsilon, max_steps=args.max_steps, tolerance=args.tolerance, travel=trained_travel(saved)
        )
        goals = args.paper_goals or saved_path(config.get("paper_goals"), args.checkpoint, "paper goals")
        if args.target is not None:
            pairs = task.initial(np.random.default_rng(args.seed), args.episodes, {"target_state": args.target})
        else:  # a seed's pairs as rl.benchmark and the sweeps draw them
            pairs = evaluation_pairs(task, args.episodes, args.seed, goals)
        with torch.no_grad():
            result = run_episodes(
                agent,
                task,
                pairs,
                args.max_steps,
                args.epsilon,
                PolicyView.of(config),
            )
    except OpticsTwinError as error:
        return error_exit(error)
    label = environment_label(backend_name, surrogate)
    default = f".eval_{label}_eps{args.epsilon:g}_k{args.max_steps}_n{args.episodes}_seed{args.seed}.csv"
    out = Path(args.out) if args.out else default_episodes_file(Path(args.checkpoint), default)
    try:
        write_episodes(out, result)
    except OSError as error:  # a full disk, a read-only folder: the previous file (if any) is left whole
        return error_exit(UsageError(f"{out}: cannot write the per-episode CSV ({error.strerror}); nothing written"))
    summary = {
        **result.summary(),
        "epsilon": args.epsilon,
        "max_steps": args.max_steps,
        "seed": args.seed,
        "backend": backend_name,
        "targets": "given" if args.target is not None else "the paper's goals" if goals else "spots",
        "episodes_file": str(out),
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(
            f"{summary['episodes']} episodes, epsilon {args.epsilon} mm, max-steps {args.max_steps}, "
            f"backend {backend_name}: coverage {summary['coverage']:.3f}, avg(k) {summary['avg_k']:.2f}, "
            f"beam lost {100 * summary['beam_lost']:.1f} %  (per-episode results: {out})"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
