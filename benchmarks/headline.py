"""The README's headline table: each beamline, judged three ways, aligned three ways, within 10 steps.

    python -m benchmarks.reproduce headline --into-results  # results/headline: 200 pairs, pair seed 0, ~40 min
    python -m benchmarks.headline --quick --out runs/headline_quick

Judges (columns of rl.transfer's matrix, docs/sim2real.md): the **drawing** (the nominal twin), the **calibrated
twin** (the drawing fitted to 300 of the paper's Zemax samples) and the **machine stand-in** (a model of the
paper's measurements kept out of every fit: system1's MLP fitted to them, read through the camera; system2's
drawing calibrated on them, since its MLP is off by more than epsilon). Methods:

- the **attention agent** a user would pick (checkpoints/manifest.yaml): trained on the drawing for the drawing,
  trained on the calibrated twin for the other two judges (it never saw the machine);
- the **model-based aligner** (rl.aligners.ModelAligner), with the drawing or the calibrated twin as its model;
- the **best baseline** of the paper's at 10 iterations (GA in every committed table, results/README.md), which
  needs no model: one iteration is a population of 50 measurements, so its avg(k) counts generations.

Each cell: coverage at eps 0.05 and 0.1 mm (WMAE) within 10 steps, and avg(k) (the paper's first-hit metric, 10
for a miss), over ``--pairs`` seeded (initial, target) pairs per pair seed. The paper's Table 1 figure (its
environment was an MLP fitted to the same Zemax samples) is printed beside the agent and GA rows.
"""

from __future__ import annotations

import argparse
import csv
import shlex
import sys
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from optics_twin.errors import OpticsTwinError, error_exit
from optics_twin.extras import require_baselines
from rl.baselines import BaselineSettings, coverage_and_avg_k, run_method
from rl.evaluate import evaluation_pairs, sample_sd
from rl.transfer import Paths, columns, evaluate_agent, evaluate_model

MAX_K = 10
EPSILONS = (0.05, 0.1)
BASELINE = "GA"
SYSTEMS = {
    # system: (machine stand-in kind, agent on the drawing, agent on the calibrated twin)
    "system1": ("mlp", "checkpoints/agents/system1_agent.pt", "checkpoints/agents/system1_agent_calibrated.pt"),
    "system2": ("twin", "checkpoints/agents/system2_agent.pt", "checkpoints/agents/system2_agent_calibrated.pt"),
}
PAPER = {"attention agent": "OURS", f"best baseline ({BASELINE})": BASELINE}


def paper_figures(path: str | Path = "data/reference/paper_table1.csv") -> dict:
    """(system, paper method, epsilon) -> (coverage, avg_k) at max(k) 10, from the paper's Table 1."""
    figures = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(line for line in f if not line.startswith("#")):
            if int(row["max_k"]) == MAX_K:
                figures[(row["system"], row["method"], float(row["epsilon"]))] = (
                    float(row["coverage"]),
                    float(row["avg_k"]),
                )
    return figures


def baseline_cell(column, pairs, settings: BaselineSettings, seed: int) -> dict:
    starts, _, targets = pairs
    trace = run_method(BASELINE, column.task, starts, targets, MAX_K, seed, settings)
    out = {}
    for eps in EPSILONS:
        coverage, avg_k, _ = coverage_and_avg_k(trace.best_wmae, eps, MAX_K)
        out[f"coverage_eps{eps}_k{MAX_K}"], out[f"avg_k_eps{eps}_k{MAX_K}"] = coverage, avg_k
    return out


def measure(system: str, pairs_n: int, seeds: list[int], baseline_pairs: int, settings, progress) -> list[dict]:
    machine_kind, drawing_agent, calibrated_agent = SYSTEMS[system]
    paths = Paths(system, 300)
    rows = []
    for column in columns(paths, MAX_K, machine_kind):
        on_drawing = column.name == "nominal twin"
        agent = drawing_agent if on_drawing else calibrated_agent
        model = str(paths.beamline if on_drawing else paths.calibrated)
        judge = {"nominal twin": "drawing"}.get(column.name, column.name.replace(" (twin)", ""))
        for seed in seeds:
            pairs = evaluation_pairs(column.task, pairs_n, seed)
            with torch.no_grad():
                cells = {
                    "attention agent": evaluate_agent(agent, column, pairs, MAX_K),
                    "model-based aligner": evaluate_model(model, column, pairs, MAX_K),
                }
            few = tuple(part[:baseline_pairs] for part in pairs)
            cells[f"best baseline ({BASELINE})"] = baseline_cell(column, few, settings, seed)
            for method, metrics in cells.items():
                n = baseline_pairs if method.startswith("best") else pairs_n
                uses = {"attention agent": agent, "model-based aligner": model}.get(method, "no model")
                rows.append({"system": system, "judge": judge, "method": method, "seed": seed, "pairs": n} | metrics)
                rows[-1]["uses"] = uses
            progress.update(1)
    return rows


def markdown(rows: list[dict], paper: dict) -> str:
    lines = [
        "| beamline | method | drawing | calibrated twin | machine stand-in | paper (its MLP environment) |",
        "|---|---|---|---|---|---|",
    ]
    systems = list(dict.fromkeys(r["system"] for r in rows))
    for system in systems:
        for method in dict.fromkeys(r["method"] for r in rows if r["system"] == system):
            cells = []
            for judge in ("drawing", "calibrated twin", "machine stand-in"):
                mine = [r for r in rows if (r["system"], r["method"], r["judge"]) == (system, method, judge)]
                parts = []
                for eps in EPSILONS:
                    cover = np.array([r[f"coverage_eps{eps}_k{MAX_K}"] for r in mine])
                    avg_k = np.mean([r[f"avg_k_eps{eps}_k{MAX_K}"] for r in mine])
                    spread = f" ± {sample_sd(cover):.3f}" if len(cover) > 1 else ""
                    parts.append(f"{cover.mean():.3f}{spread} / {avg_k:.2f}")
                cells.append(" · ".join(parts))
            theirs = [paper.get((system, PAPER[method], eps)) for eps in EPSILONS] if method in PAPER else []
            paper_cell = " · ".join(f"{c:.3f} / {k:.2f}" for c, k in theirs if theirs) if all(theirs) else ""
            lines.append(f"| {system} | {method} | " + " | ".join(cells) + f" | {paper_cell} |")
    return "\n".join(lines) + "\n"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.headline", description=__doc__.split("\n\n")[0])
    parser.add_argument("--systems", nargs="+", choices=list(SYSTEMS), default=list(SYSTEMS))
    parser.add_argument("--pairs", type=int, default=200, help="(initial, target) pairs per pair seed")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], help="seeds of the pairs")
    parser.add_argument("--baseline-pairs", type=int, default=100, help="pairs of these that GA runs on")
    parser.add_argument("--out", default="runs/headline", help="output folder (table.md, table.csv, command.txt)")
    parser.add_argument("--quick", action="store_true", help="4 pairs, GA on 2 with a population of 6: for CI")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    settings = BaselineSettings()
    if args.quick:
        args.pairs, args.baseline_pairs = 4, 2
        settings = BaselineSettings(ga_population=6)
    try:
        require_baselines([BASELINE], "benchmarks.headline")
        if min(args.pairs, args.baseline_pairs) < 1 or args.baseline_pairs > args.pairs:
            raise OpticsTwinError("--pairs and --baseline-pairs must be >= 1, and --baseline-pairs <= --pairs")
        started = time.perf_counter()
        rows = []
        with tqdm(total=3 * len(args.seeds) * len(args.systems), desc="headline", unit="cell") as progress:
            for system in args.systems:
                rows += measure(system, args.pairs, args.seeds, args.baseline_pairs, settings, progress)
        seconds = time.perf_counter() - started
    except OpticsTwinError as error:
        return error_exit(error)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    table = markdown(rows, paper_figures())
    header = (
        f"Coverage / avg(k) at eps 0.05 · eps 0.1 mm within {MAX_K} steps; {args.pairs} pairs per pair seed "
        f"{args.seeds} (GA on the first {args.baseline_pairs}); agents: training seed 42 "
        "(checkpoints/manifest.yaml). Made by `python -m benchmarks.headline "
        + shlex.join(argv if argv is not None else sys.argv[1:])
        + "`.\n\n"
    )
    (out / "table.md").write_text(header + table)
    with open(out / "table.csv", "w", newline="") as f:
        fields = list(dict.fromkeys(k for r in rows for k in r))
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    command = "python -m benchmarks.headline " + shlex.join(argv if argv is not None else sys.argv[1:])
    (out / "command.txt").write_text(f"{command}\n# {seconds:.0f} s\n")
    print(header + table)
    print(f"wrote {out}/table.md, table.csv, command.txt ({seconds:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
