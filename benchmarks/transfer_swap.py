"""Where an agent's sim-to-real gap comes from: its coverage on the machine stand-in, on the calibrated
twin, and on two hybrids that take the spot centre from one and the semi-axes from the other.

    python benchmarks/transfer_swap.py --system system1 \
        --agents 'calibrated twin=checkpoints/agents/system1_agent_calibrated.pt' \
        --out results/transfer/system1

An agent that aligns the twin but not the machine meets a machine that differs from the twin in how
the centre moves, in how the sizes move, or both; swapping one of them at a time says which one it
fails on. The hybrids read both models at the same DOFs (the beam counts as arrived where both see
it), and every environment draws its own seeded (initial, target) pairs as ``rl.transfer`` does.
``--size-readout none`` drops the calibrated twin's empirical size readout (its ``dof_slopes``), to
see what the twin without it gives. Writes ``swap.md`` and ``swap.csv``. Coverage within 10 steps
(max(k) 10), lengths mm.
"""

from __future__ import annotations

import csv
import shlex
import sys
import time
from pathlib import Path

import numpy as np
import torch

from optics_twin import cli
from optics_twin.backends import RaytraceBackend
from optics_twin.calibrate.size_readout import without_slopes
from optics_twin.errors import OpticsTwinError, error_exit
from rl.env import AlignmentTask
from rl.evaluate import evaluation_pairs
from rl.transfer import Column, Paths, columns, evaluate_agent


class Hybrid:
    """A backend whose centres come from ``centre`` and semi-axes from ``size`` (both read at the same DOFs)."""

    def __init__(self, centre, size):
        self.centre, self.size, self.beamline = centre, size, centre.beamline

    def state(self, dofs):
        centres, arrived_c = self.centre.state(dofs)
        sizes, arrived_s = self.size.state(dofs)
        states = np.array(centres, float)
        states[:, 2:] = np.asarray(sizes, float)[:, 2:]
        arrived = np.asarray(arrived_c, bool) & np.asarray(arrived_s, bool)
        return np.where(arrived[:, None], states, 0.0), arrived


def build_parser() -> cli.Parser:
    parser = cli.Parser(prog="python benchmarks/transfer_swap.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--system", choices=["system1", "system2"], default="system1")
    parser.add_argument("--calibration-samples", type=cli.at_least(10), default=300)
    parser.add_argument("--agents", nargs="+", required=True, metavar="LABEL=CKPT")
    parser.add_argument("--pairs", type=cli.positive_int, default=300)
    parser.add_argument("--seed", type=cli.seed, default=0)
    parser.add_argument("--size-readout", choices=["as-is", "none"], default="as-is")
    parser.add_argument("--out", type=cli.results_folder, help="folder for swap.md and swap.csv")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    torch.set_num_threads(1)
    started = time.perf_counter()
    agents = dict(item.split("=", 1) for item in args.agents)
    try:
        _, calibrated, machine_column = columns(Paths(args.system, args.calibration_samples), 10)
        machine, twin_beamline = machine_column.task.backend, calibrated.task.backend.beamline
        if args.size_readout == "none":
            twin_beamline = without_slopes(twin_beamline)
        twin = RaytraceBackend(twin_beamline)
        environments = {
            "machine stand-in": machine,
            "machine centres + twin sizes": Hybrid(machine, twin),
            "twin centres + machine sizes": Hybrid(twin, machine),
            "calibrated twin": twin,
        }
        rows = []
        for label, checkpoint in agents.items():
            for name, backend in environments.items():
                task = AlignmentTask(backend, max_steps=10)
                pairs = evaluation_pairs(task, args.pairs, args.seed)
                metrics = evaluate_agent(checkpoint, Column(name, task), pairs, 10)
                rows.append({"agent": label, "environment": name, **metrics})
                print(
                    f"{label:32s} {name:30s} eps 0.05: {metrics['coverage_eps0.05_k10']:.3f}  "
                    f"eps 0.1: {metrics['coverage_eps0.1_k10']:.3f}  lost {100 * metrics['beam_lost']:.1f} %",
                    flush=True,
                )
    except OpticsTwinError as error:
        return error_exit(error)
    lines = [
        f"### {args.system}: which half of the spot an agent fails on ({args.pairs} pairs, seed {args.seed}, "
        f"max(k) 10, twin size readout: {args.size_readout})",
        "",
        "| agent | " + " | ".join(environments) + " |",
        "|---|" + "---|" * len(environments),
    ]
    for label in agents:
        cells = [
            f"{r['coverage_eps0.05_k10']:.3f} / {r['coverage_eps0.1_k10']:.3f}" for r in rows if r["agent"] == label
        ]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", "cells: coverage at eps 0.05 / eps 0.1 within 10 steps."]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        suffix = "" if args.size_readout == "as-is" else "_no_size_readout"
        (out / f"swap{suffix}.md").write_text(
            text + f"\n`python benchmarks/transfer_swap.py {shlex.join(sys.argv[1:])}` "
            f"({time.perf_counter() - started:.0f} s)\n"
        )
        with open(out / f"swap{suffix}.csv", "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        print(f"wrote {out}/swap{suffix}.md, swap{suffix}.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
