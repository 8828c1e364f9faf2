"""Coverage against camera noise: the agent and the model-based aligner as Bluesky plans on the simulated
beamline, reading the spot from a camera image whose noise is scaled from none to many times the default.

    python benchmarks/camera_noise.py beamlines/system1.yaml \
        --agent checkpoints/agents/system1_paper_recipe_attention.pt \
        --out results/bluesky

For each noise factor (0: a noiseless image; 1: the default camera, docs/beamline-use.md), the same
seeded pairs as ``rl.evaluate`` draws are aligned through ``rl.plans.align`` with ``--camera image``,
and the first reading within epsilon counts as success (the paper's metric). Also runs the ``exact``
camera (the traced spot) as the reference that reproduces ``rl.evaluate``. Writes ``noise.csv``,
``noise.md`` and ``coverage_vs_noise.png``.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np
from bluesky import RunEngine

from optics_twin import cli
from optics_twin.backends import RaytraceBackend
from optics_twin.beamline import load
from optics_twin.camera import CameraModel
from optics_twin.devices import SimulatedBeamline
from rl.aligners import make_aligner
from rl.env import AlignmentTask
from rl.evaluate import evaluation_pairs
from rl.plans import align


def coverage(method, beamline, agent, pairs, epsilon, max_steps, camera, exact, seed):
    sim = SimulatedBeamline(beamline, camera, seed=seed, exact=exact)
    engine = RunEngine({}, call_returns_result=True)
    successes, steps = [], []
    for i in range(len(pairs[0])):
        sim.move_to(pairs[0][i])
        result = engine(
            align(make_aligner(method, beamline, agent), sim.motors, sim.camera, pairs[2][i], epsilon, max_steps)
        ).plan_result
        successes.append(result["success"])
        steps.append(result["steps"] if result["success"] else max_steps)
    return float(np.mean(successes)), float(np.mean(steps))


def build_parser() -> argparse.ArgumentParser:
    parser = cli.Parser(prog="python benchmarks/camera_noise.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("beamline", type=cli.existing_file, help="beamline YAML")
    parser.add_argument("--agent", required=True, type=cli.existing_file, help="agent checkpoint (.pt)")
    parser.add_argument("--pairs", type=cli.positive_int, default=50, help="seeded (start, target) pairs")
    parser.add_argument("--seed", type=cli.seed, default=0)
    parser.add_argument(
        "--noise",
        type=cli.nonnegative_float,
        nargs="+",
        default=[0.0, 1.0, 3.0, 10.0, 30.0],
        help="camera noise factors (1 = the default camera)",
    )
    parser.add_argument(
        "--epsilon", type=cli.positive_float, nargs="+", default=[0.05, 0.1], help="success threshold, mm"
    )
    parser.add_argument("--max-steps", type=cli.positive_int, default=10)
    parser.add_argument("--out", required=True, type=cli.results_folder, help="folder for noise.csv/md/png")
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    beamline = load(args.beamline)
    pairs = evaluation_pairs(AlignmentTask(RaytraceBackend(beamline)), args.pairs, args.seed)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows, started = [], time.perf_counter()
    for method in ("agent", "gradient"):
        for eps in args.epsilon:
            cov, k = coverage(method, beamline, args.agent, pairs, eps, args.max_steps, CameraModel.ideal(), True, 0)
            rows.append(
                {"method": method, "epsilon": eps, "camera": "exact", "noise": 0.0, "coverage": cov, "avg_k": k}
            )
            print(rows[-1], flush=True)
            for noise in args.noise:
                camera = CameraModel.default().scaled(noise)
                cov, k = coverage(method, beamline, args.agent, pairs, eps, args.max_steps, camera, False, args.seed)
                rows.append(
                    {"method": method, "epsilon": eps, "camera": "image", "noise": noise, "coverage": cov, "avg_k": k}
                )
                print(rows[-1], flush=True)
    with open(out / "noise.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    lines = [
        f"### {beamline.name}: coverage / avg(k) through the Bluesky plan, {args.pairs} pairs (seed {args.seed}), "
        f"max-steps {args.max_steps}",
        "",
        "| method | epsilon | exact (traced spot) | " + " | ".join(f"image, noise x{n:g}" for n in args.noise) + " |",
        "|---|---|---|" + "---|" * len(args.noise),
    ]
    for method in ("agent", "gradient"):
        for eps in args.epsilon:
            cells = [
                f"{r['coverage']:.3f} / {r['avg_k']:.2f}" for r in rows if r["method"] == method and r["epsilon"] == eps
            ]
            lines.append(f"| {method} | {eps} | " + " | ".join(cells) + " |")
    lines.append(
        f"\n{time.perf_counter() - started:.0f} s. Command: python benchmarks/camera_noise.py "
        + " ".join(argv if argv is not None else sys.argv[1:])
    )
    (out / "noise.md").write_text("\n".join(lines) + "\n")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 4))
    ax = fig.subplots()
    for method, style in (("agent", "o-"), ("gradient", "s--")):
        for eps in args.epsilon:
            points = [
                (max(r["noise"], 0.3), r["coverage"])
                for r in rows
                if r["method"] == method and r["epsilon"] == eps and r["camera"] == "image"
            ]
            ax.plot(*zip(*points, strict=True), style, label=f"{method}, eps {eps}")
    ax.set_xscale("log")
    ax.set_xlabel("camera noise, times the default (0 drawn at 0.3)")
    ax.set_ylabel("coverage")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{beamline.name}: alignment through the camera image")
    fig.tight_layout()
    fig.savefig(out / "coverage_vs_noise.png", dpi=120)
    print((out / "noise.md").read_text())
    print(f"wrote {out}/noise.csv, noise.md, coverage_vs_noise.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
