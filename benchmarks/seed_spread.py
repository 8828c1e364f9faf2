"""Held-out figures of several training seeds of one recipe: each seed, their mean and spread, and the paper's.

    python benchmarks/seed_spread.py runs/system1-attention-42/best.pt runs/system1-attention-0/best.pt \\
        runs/system1-attention-1/best.pt

Evaluates every checkpoint's deterministic policy on the same seeded (initial, target) pairs
(``--pairs`` per ``--pair-seeds`` value, drawn on the checkpoints' own beamline, none of them the
training runs' evaluation pairs) within ``--max-steps`` steps, at epsilon 0.1 and 0.05 mm, and prints a
Markdown table: coverage / avg(k) and the fraction of episodes that lost the beam before their end (at
their first hit of epsilon, as ``rl.evaluate`` stops them) per checkpoint and pair seed, then the mean
and sample standard deviation over the checkpoints (the training seeds), beside the paper's Table 1
figure for the agent's kind where ``--paper-figures`` has it. All checkpoints must share a beamline.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from optics_twin import cli
from optics_twin.errors import OpticsTwinError, error_exit
from rl.aligners.guard import check_guard_options
from rl.benchmark import AGENT_LABELS, paper_name, read_paper_figures
from rl.evaluate import HELD_OUT_EPSILONS, sample_sd, score_checkpoints

EPSILONS = HELD_OUT_EPSILONS


def spread(values: list[float]) -> str:
    """``mean ± sample std`` (just the value for one)."""
    if len(values) == 1:
        return f"{values[0]:.3f}"
    return f"{np.mean(values):.3f} ± {sample_sd(values):.3f}"


def markdown(rows: list[dict], paper: dict, max_steps: int) -> str:
    columns = [f"eps {eps}: coverage / avg(k)" for eps in EPSILONS]
    lost_header = "beam lost (eps " + " / ".join(str(e) for e in EPSILONS) + ")"
    lines = [f"| checkpoint | pairs seed | {' | '.join(columns)} | {lost_header} |", "|---|---|---|---|---|"]
    for r in rows:
        cells = " | ".join(f"{r[f'coverage_{e}']:.3f} / {r[f'avg_k_{e}']:.2f}" for e in EPSILONS)
        lost = " / ".join(f"{100 * r[f'beam_lost_{e}']:.1f}" for e in EPSILONS)
        lines.append(f"| {Path(r['checkpoint']).name} | {r['pair_seed']} | {cells} | {lost} % |")
    for seed in dict.fromkeys(r["pair_seed"] for r in rows):
        group = [r for r in rows if r["pair_seed"] == seed]
        if len(group) < 2:
            continue  # one checkpoint: its rows say it all
        cells = " | ".join(
            f"**{spread([g[f'coverage_{e}'] for g in group])}** / {spread([g[f'avg_k_{e}'] for g in group])}"
            for e in EPSILONS
        )
        lost = " / ".join(spread([100 * g[f"beam_lost_{e}"] for g in group]) for e in EPSILONS)
        lines.append(f"| mean ± sample std, {len(group)} checkpoints | {seed} | {cells} | {lost} % |")
    kind = paper_name(AGENT_LABELS.get(rows[0]["kind"], rows[0]["kind"]))
    figures = [paper.get((kind, e, max_steps)) for e in EPSILONS]
    if all(figures):
        cells = " | ".join(f"{c:.3f} / {k:.2f}" for c, k in figures)
        lines.append(f"| paper, Table 1 ({kind}) | 500 x 3 seeds | {cells} | |")
    return "\n".join(lines) + "\n"


def build_parser() -> cli.Parser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = cli.Parser(prog="python benchmarks/seed_spread.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoints", nargs="+", type=cli.existing_file, help="agent checkpoints (.pt), one per seed")
    parser.add_argument("--pairs", type=cli.positive_int, default=500, help="(initial, target) pairs per pair seed")
    parser.add_argument("--pair-seeds", type=cli.seed, nargs="+", default=[0, 1], help="seeds of the pairs")
    parser.add_argument("--max-steps", type=cli.positive_int, default=10, help="steps allowed per episode")
    parser.add_argument(
        "--guard", type=cli.existing_file, help="beamline YAML: pass every move through a sensor guard with this model"
    )
    parser.add_argument(
        "--guard-fallback",
        action="store_true",
        help="with --guard: where the guard would hold the policy still, take the model-based aligner's move",
    )
    parser.add_argument("--paper-figures", default="data/reference/paper_table1.csv", help="the paper's Table 1 (CSV)")
    parser.add_argument("--workers", type=cli.positive_int, default=1, help="cells at once, as Ray tasks")
    parser.add_argument("--address", help="a running Ray cluster to spread the cells over")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        check_guard_options(args.guard, args.guard_fallback)
        rows, system = score_checkpoints(
            args.checkpoints,
            args.pair_seeds,
            args.pairs,
            args.max_steps,
            args.guard,
            args.guard_fallback,
            workers=args.workers,
            address=args.address,
        )
    except OpticsTwinError as error:
        return error_exit(error)
    behind = f", behind a sensor guard with {args.guard} as its model" if args.guard else ""
    behind += " (falling back on the model-based aligner where it would hold still)" if args.guard_fallback else ""
    print(f"{args.pairs} pairs per pair seed, max(k) {args.max_steps}; {system}{behind}")
    print(markdown(rows, read_paper_figures(Path(args.paper_figures), system), args.max_steps))
    return 0


if __name__ == "__main__":
    sys.exit(main())
