"""Where an agent's episodes stop improving: the error after every step, split into its centre and size parts.

    python benchmarks/episode_profile.py checkpoints/agents/system2_agent.pt --pairs 200 --steps 30

Runs the agent's deterministic policy on seeded (initial, target) pairs for ``--steps`` steps without
stopping at epsilon, and prints per step the median WMAE (mm), its centre part (mean |dcx|, |dcy|) and
its size part (beta times mean |da|, |db|), and the fractions of episodes within 0.1 and 0.05 mm at that
step. For the episodes that never reached 0.1 mm in the first 10 steps it prints how far their last step
moved the spot, how many DOFs sit at a range limit, and whether the centre or the size part dominates:
an agent whose failures hover (move a little, stay near the target) lacks precision; one whose failures
are frozen (the same clipped move every step) cannot see its range limits. Last, it splits the failures by
where the target lies: in the sensor's outer band (centre beyond ``EDGE_BAND`` of the half-width or
half-height) or inside it, since targets near the edge are where system2's agents fail most.
"""

from __future__ import annotations

import sys

import numpy as np
import torch

from optics_twin import cli
from optics_twin.backends import make_backend
from optics_twin.errors import OpticsTwinError, error_exit
from rl.aligners.policy import PolicyView
from rl.env import AlignmentTask
from rl.evaluate import run_episodes

FAILURE_HORIZON = 10  # steps: an episode "fails" if it is not within 0.1 mm at any of its first 10 steps
EDGE_BAND = 0.8  # a target "near the edge": its centre beyond this fraction of the sensor's half-width or half-height


def near_edge(targets: np.ndarray, width: float, height: float, band: float = EDGE_BAND) -> np.ndarray:
    """Which target states ``(n, 4)`` (mm) have their centre in the sensor's outer band: |cx| beyond
    ``band`` times half the ``width`` or |cy| beyond ``band`` times half the ``height`` (mm)."""
    return (np.abs(targets[:, 0]) > band * width / 2) | (np.abs(targets[:, 1]) > band * height / 2)


def error_parts(states: np.ndarray, targets: np.ndarray, beta: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """The centre part (mean |dcx|, |dcy|, mm) and size part (beta times mean |da|, |db|, mm) of WMAE, per
    step: ``states`` (n, steps + 1, 4), ``targets`` (n, 4); their sum is the WMAE."""
    error = np.abs(states - targets[:, None])
    return error[..., :2].mean(-1), beta * error[..., 2:].mean(-1)


def profile(agent, config: dict, pairs: int, steps: int, seed: int) -> dict:
    """Per-step error parts of ``pairs`` seeded episodes of ``steps`` steps each (no early stop)."""
    backend = make_backend(config["backend"], config["beamline"], config.get("surrogate"))
    task = AlignmentTask(backend, max_steps=steps)
    episodes = task.initial(np.random.default_rng(seed), pairs, None)
    with torch.no_grad():
        result = run_episodes(agent, task, episodes, steps, 0.0, PolicyView.of(config))
    centre, size = error_parts(result.states, episodes[2], task.beta)
    total = result.history  # the WMAE after every step (inf once lost), already computed by the episode loop
    horizon = min(FAILURE_HORIZON, steps)
    failed = ~(total[:, : horizon + 1] <= 0.1).any(axis=1) & ~result.lost
    last_move = np.abs(result.states[:, -1] - result.states[:, -2]).max(-1)
    final = result.dofs[:, -1]
    at_limit = (np.isclose(final, task.low) | np.isclose(final, task.high)).sum(-1)
    return {
        "centre": centre,
        "size": size,
        "total": total,
        "failed": failed,
        "lost": result.lost,
        "last_move": last_move,
        "at_limit": at_limit,
        "near_edge": near_edge(episodes[2], backend.beamline.detector.width, backend.beamline.detector.height),
    }


def _fail_rate(failed: np.ndarray, group: np.ndarray) -> str:
    return f"{np.mean(failed[group]):.1%}" if group.any() else "-"


def build_parser() -> cli.Parser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = cli.Parser(prog="python benchmarks/episode_profile.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", type=cli.existing_file, help="agent checkpoint (.pt)")
    parser.add_argument("--pairs", type=cli.positive_int, default=200, help="seeded (initial, target) pairs")
    parser.add_argument("--steps", type=cli.positive_int, default=30, help="steps per episode (no early stop)")
    parser.add_argument("--seed", type=cli.seed, default=0, help="seed of the pairs")
    return parser


def main(argv: list[str] | None = None) -> int:
    from rl.checkpoints import load_agent

    args = build_parser().parse_args(argv)
    try:
        agent, saved = load_agent(args.checkpoint)
        result = profile(agent, saved["config"], args.pairs, args.steps, args.seed)
    except OpticsTwinError as error:
        return error_exit(error)
    centre, size, total = result["centre"], result["size"], result["total"]
    print(f"{args.checkpoint}: {args.pairs} pairs (seed {args.seed}), {args.steps} steps, no early stop")
    print("| step | median WMAE (mm) | centre part | size part | within 0.1 mm | within 0.05 mm |")
    print("|---|---|---|---|---|---|")
    for k in range(args.steps + 1):
        print(
            f"| {k} | {np.median(total[:, k]):.3f} | {np.median(centre[:, k]):.3f} | {np.median(size[:, k]):.3f} "
            f"| {np.mean(total[:, k] <= 0.1):.3f} | {np.mean(total[:, k] <= 0.05):.3f} |"
        )
    failed = result["failed"]
    print(f"beam lost: {result['lost'].mean():.1%}")
    if failed.any():
        print(
            f"never within 0.1 mm in the first {min(FAILURE_HORIZON, args.steps)} steps: {failed.mean():.1%}; "
            f"their last step moved the spot {np.median(result['last_move'][failed]):.4f} mm (median), "
            f"{np.mean(result['last_move'][failed] < 1e-4):.1%} frozen (< 1e-4 mm), "
            f"{np.median(result['at_limit'][failed]):.0f} DOFs at a range limit (median; "
            f"{np.median(result['at_limit'][~failed]):.0f} in the others), centre part dominating in "
            f"{np.mean(centre[failed, -1] > size[failed, -1]):.1%}"
        )
        edge = result["near_edge"]
        print(
            f"by target (edge band {EDGE_BAND:g} of the half-sensor): {edge.sum()} near the sensor's edge, "
            f"{_fail_rate(failed, edge)} of them fail; {(~edge).sum()} inside, {_fail_rate(failed, ~edge)} fail"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
