"""Record one alignment episode in Rerun, step by step: a trained agent's or the model-based aligner's.

    python -m viz.episode CHECKPOINT --beamline beamlines/system1.yaml --save episode.rrd
    python -m viz.episode CHECKPOINT --rerun --seed 3 --max-steps 10 --epsilon 0.05
    python -m viz.episode --method gradient --beamline beamlines/system1.yaml --save gradient.rrd

On the ``step`` timeline: the mirrors at their current poses, the rays (always traced, whatever
backend the agent was trained on, since only the tracer has rays), the detector hits with the spot and
target ellipses, WMAE against the epsilon line, the state against the target, every DOF's value, and
the actor's attention weights as a bar chart (the paper's Figure 5, live). The episode is drawn from
``--seed`` with the environment's reset rules and runs the deterministic policy until WMAE <= epsilon,
the beam is lost, or ``--max-steps``.
"""

from __future__ import annotations

import sys

import numpy as np
import rerun as rr

from optics_twin import cli
from optics_twin.backends import RaytraceBackend
from optics_twin.beamline import load
from optics_twin.errors import OpticsTwinError, UsageError, error_exit
from rl.aligners import make_aligner
from rl.checkpoints import load_agent, saved_path
from rl.env import AlignmentTask, wmae
from rl.evaluate import evaluation_pairs
from viz.rerun_log import close_recording, log_beamline, log_detector, log_rays, open_recording

STATE_NAMES = ("cx", "cy", "a", "b")


def record_episode(
    checkpoint,
    beamline_path=None,
    seed=0,
    max_steps=10,
    epsilon=0.05,
    save=None,
    spawn=False,
    max_rays=150,
    method: str = "agent",
) -> dict:
    """Run and record one episode; return its outcome and how many steps were logged."""
    if beamline_path is None:
        if checkpoint is None:
            raise UsageError("give --beamline (or an agent CHECKPOINT, whose beamline is used)")
        beamline_path = saved_path(load_agent(checkpoint)[1]["config"]["beamline"], checkpoint, "beamline")
    beamline = load(beamline_path)
    aligner = make_aligner(method, beamline, checkpoint)
    task = AlignmentTask(RaytraceBackend(beamline), epsilon=epsilon, max_steps=max_steps)
    dofs, states, targets = (a[0] for a in evaluation_pairs(task, 1, seed))
    aligner.reset(task, dofs[None].copy(), states[None].copy(), targets[None].copy())
    rec = open_recording(f"episode-{beamline.name}-{seed}", save=save, spawn=spawn, episode=True)
    rec.log("metrics/wmae", rr.SeriesLines(names="WMAE", colors=(255, 200, 60)), static=True)
    rec.log("metrics/epsilon", rr.SeriesLines(names="epsilon", colors=(160, 160, 160)), static=True)
    for name in STATE_NAMES:
        rec.log(f"target/{name}", rr.SeriesLines(names=f"target {name}", widths=1.0), static=True)
    log_beamline(rec, beamline, dofs, static=True)
    outcome = {"success": False, "lost": False, "steps": 0, "method": aligner.name}
    active = np.ones(1, bool)
    for k in range(max_steps + 1):
        rec.set_time("step", sequence=k)
        spot = beamline.spot(dofs[None], paths=True)
        valid = bool(spot.stats.valid[0])
        log_beamline(rec, beamline, dofs, static=False)
        log_rays(rec, beamline, spot, max_rays=max_rays)
        log_detector(rec, beamline, spot, target=targets)
        error = float(wmae(spot.stats.state[0].numpy(), targets)) if valid else float("nan")
        if valid:
            rec.log("metrics/wmae", rr.Scalars(error))
        rec.log("metrics/epsilon", rr.Scalars(epsilon))
        for i, name in enumerate(STATE_NAMES):
            if valid:
                rec.log(f"state/{name}", rr.Scalars(float(spot.stats.state[0, i])))
            rec.log(f"target/{name}", rr.Scalars(float(targets[i])))
        for name, value in zip(beamline.dof_names, dofs, strict=True):
            rec.log(f"dofs/{name}", rr.Scalars(float(value)))
        outcome["steps"] = k
        if k > 0:
            aligner.observe(active, dofs[None].copy(), spot.stats.state.numpy(), spot.stats.valid.numpy())
        if not valid:
            outcome["lost"] = True
            break
        if error <= epsilon:
            outcome["success"] = True
            break
        if k == max_steps:
            break
        action = aligner.propose(active)
        weights = getattr(aligner, "last_attention", None)
        if weights is not None:
            rec.log("attention", rr.BarChart(weights[0]))
        dofs = task.move(dofs[None], action)[0][0]
    close_recording(rec)
    return outcome


def build_parser() -> cli.Parser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = cli.Parser(prog="python -m viz.episode", description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", nargs="?", help="agent checkpoint (.pt); not needed with --method gradient")
    parser.add_argument(
        "--method",
        choices=["agent", "gradient", "lm-broyden"],
        default="agent",
        help="record the agent, or a model-based aligner using the beamline as its model",
    )
    parser.add_argument("--beamline", help="beamline YAML (default: the checkpoint's; must have the same physics)")
    parser.add_argument("--seed", type=cli.seed, default=0, help="seed of the (initial, target) pair")
    parser.add_argument("--max-steps", type=cli.positive_int, default=10, help="steps before the episode stops")
    parser.add_argument("--epsilon", type=cli.positive_float, default=0.05, help="success threshold on WMAE, mm")
    parser.add_argument("--max-rays", type=cli.positive_int, default=150, help="rays drawn per step")
    parser.add_argument("--save", type=cli.output_file_of(".rrd"), metavar="FILE.rrd", help="write a Rerun recording")
    parser.add_argument("--rerun", action="store_true", help="spawn the viewer")
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not (args.save or args.rerun):
        parser.error("give --save FILE.rrd or --rerun")
    try:
        outcome = record_episode(
            args.checkpoint,
            args.beamline,
            args.seed,
            args.max_steps,
            args.epsilon,
            save=args.save,
            spawn=args.rerun and not args.save,
            max_rays=args.max_rays,
            method=args.method,
        )
    except OpticsTwinError as error:
        return error_exit(error)
    verdict = "reached the target" if outcome["success"] else ("lost the beam" if outcome["lost"] else "stopped")
    print(
        f"episode seed {args.seed}: {verdict} after {outcome['steps']} steps"
        + (f"; wrote {args.save}" if args.save else "")
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
