"""Run the whole loop as a beamline would: Bluesky's RunEngine, ophyd devices, the aligner as a plan.

    python -m rl.bluesky_demo beamlines/system1.yaml --agent checkpoints/agents/system1_paper_recipe_attention.pt
    python -m rl.bluesky_demo beamlines/system1.yaml --method gradient --seed 3
    python -m rl.bluesky_demo beamlines/system1.yaml --method blop --max-steps 30
    python -m rl.bluesky_demo beamlines/system1.yaml --agent CKPT --episodes 100 --camera exact   # = rl.evaluate
    python -m rl.bluesky_demo beamlines/system1.yaml --method gradient --dry-run   # bluesky's summarize_plan

Builds the simulated beamline from the YAML (:mod:`optics_twin.devices`: one motor per DOF, a camera
imaging the spot), puts the motors at a seeded random start whose beam reaches the camera, draws a
target the same way (or ``--target``), and runs :func:`rl.plans.align` headless, printing every
reading. ``--camera image`` (default) fits the spot from a rendered camera image with the default
noise (``--noise`` scales it; 0 is a noiseless image); ``--camera exact`` reads the traced spot
itself, so that ``--episodes N`` reproduces ``python -m rl.evaluate`` episode for episode.
``--method blop`` runs NSLS-II's Bayesian optimisation agent (blop, with Ax) on the same devices,
from the start, as the baseline facilities use. The camera's exposure is brought into range before a
frame is trusted (halved while saturated, doubled while dim, 0.01-1000 ms; ``--fixed-exposure`` turns
that off). ``--dry-run`` prints bluesky's ``summarize_plan`` of the first episode: the moves the
aligner would make on the model, from the nominal, with nothing moved. Exit status 0 if every episode
aligned, 1 if not, 2 on bad input.
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np

from optics_twin import cli
from optics_twin.backends import RaytraceBackend
from optics_twin.beamline import load
from optics_twin.camera import CameraModel
from optics_twin.errors import OpticsTwinError, UsageError, error_exit
from optics_twin.extras import require
from rl.aligners import ALIGNER_METHODS, make_aligner
from rl.env import AlignmentTask
from rl.evaluate import evaluation_pairs


def build_parser() -> cli.Parser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = cli.Parser(prog="python -m rl.bluesky_demo", description=__doc__.split("\n\n")[0])
    parser.add_argument("beamline", help="beamline YAML file")
    parser.add_argument("--agent", type=cli.existing_file, help="agent checkpoint (for --method agent)")
    parser.add_argument(
        "--method",
        choices=[*ALIGNER_METHODS, "blop"],
        default=None,
        help="who aligns (default: agent if --agent is given, else gradient)",
    )
    parser.add_argument("--seed", type=cli.seed, default=0, help="seed of the start and target (and the noise)")
    parser.add_argument("--episodes", type=cli.positive_int, default=1, help="episodes (pairs of the seed)")
    parser.add_argument("--epsilon", type=cli.positive_float, default=0.05, help="success threshold on WMAE, mm")
    parser.add_argument("--max-steps", type=cli.positive_int, default=10, help="moves (blop: queries) allowed")
    parser.add_argument("--camera", choices=["image", "exact"], default="image", help="image fit or traced spot")
    parser.add_argument("--noise", type=cli.float_range(0, 1000), default=1.0, help="camera noise, times the default")
    parser.add_argument(
        "--exposure",
        type=cli.float_range(0, 10000, low_open=True),
        default=None,
        help="camera exposure at the start, ms (default the camera model's 10 ms)",
    )
    parser.add_argument(
        "--fixed-exposure",
        action="store_true",
        help="keep the exposure: a saturated frame then stops the plan (default: halve or double it into range)",
    )
    parser.add_argument(
        "--dry-run", action="store_true", help="print summarize_plan's moves on the model; move nothing"
    )
    parser.add_argument("--backlash", type=cli.nonnegative_float, default=0.0, help="motor backlash (mm or deg)")
    parser.add_argument("--quiet", action="store_true", help="print only the summary")
    return parser


def printer(quiet: bool):
    def callback(name, doc):
        if name == "start" and not quiet:
            print(
                f"run {doc['uid'][:8]}: {doc.get('aligner', doc.get('plan_name'))}, "
                f"target {np.round(doc.get('target', []), 4)}"
            )
        if name == "event" and not quiet:
            data = doc["data"]
            state = [data.get(f"camera_{k}", float("nan")) for k in ("cx", "cy", "a", "b")]
            wmae = data.get("aligner_wmae", float("nan"))
            print(
                f"  step {data.get('aligner_step', '?'):>2}: spot {np.round(state, 4).tolist()}  WMAE {wmae:.4f} mm"
                + (f"  ({data['aligner_message']})" if data.get("aligner_message") else "")
            )

    return callback


def run_blop(engine, sim, target, max_steps: int, start) -> float:
    """blop's Ax agent on the simulated devices, told the start configuration's reading first; returns the
    best WMAE (mm) it measured in ``max_steps`` queries (one measurement each)."""
    from blop.ax import Agent, Objective, RangeDOF

    runs: dict[str, dict] = {}
    current = {}

    def collect(name, doc):
        if name == "start":
            current["uid"] = doc["uid"]
            runs[doc["uid"]] = {"order": doc.get("blop_acquisition_order", []), "rows": []}
        elif name == "event" and "camera_beam" in doc["data"]:
            runs[current["uid"]]["rows"].append(doc["data"])

    def score(row) -> float:
        if not row["camera_beam"]:
            return float(sim.beamline.detector.width + sim.beamline.detector.height)  # the environment's penalty
        state = np.array([row[f"camera_{k}"] for k in ("cx", "cy", "a", "b")])
        return float((np.abs(state - target) * [0.5, 0.5, 1.0, 1.0]).sum())

    def evaluate(uid, suggestions):
        run = runs[uid]
        return [{"_id": sid, "wmae": score(row)} for sid, row in zip(run["order"], run["rows"], strict=False)]

    motors = list(sim.motors.values())
    dofs = [RangeDOF(actuator=m, bounds=(m.dof.low, m.dof.high), parameter_type="float") for m in motors]
    agent = Agent(
        sensors=[sim.camera],
        dofs=dofs,
        objectives=[Objective(name="wmae", minimize=True)],
        evaluation_function=evaluate,
    )
    sim.camera.trigger()
    state, beam = sim.camera.state()
    first = {"camera_beam": int(beam), **{f"camera_{k}": v for k, v in zip(("cx", "cy", "a", "b"), state, strict=True)}}
    agent.ingest([{**{m.name: float(v) for m, v in zip(motors, start, strict=True)}, "wmae": score(first)}])
    token = engine.subscribe(collect)
    try:
        engine(agent.optimize(iterations=max_steps))
    finally:
        engine.unsubscribe(token)
    values = [score(row) for run in runs.values() for row in run["rows"]]
    return min([score(first), *values])


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    method = args.method or ("agent" if args.agent else "gradient")
    try:
        if method == "agent" and not args.agent:
            raise UsageError("--method agent needs --agent CHECKPOINT")
        require("bluesky", "rl.bluesky_demo")
        from bluesky import RunEngine

        from optics_twin.devices import SimulatedBeamline
        from rl.hardware import AutoExposure
        from rl.plans import align

        beamline = load(args.beamline)
        camera = CameraModel.default().scaled(args.noise)
        if args.exposure is not None:
            camera = dataclasses.replace(camera, exposure_ms=args.exposure)
        sim = SimulatedBeamline(beamline, camera, backlash=args.backlash, seed=args.seed, exact=args.camera == "exact")
        task = AlignmentTask(RaytraceBackend(beamline))
        starts, _, targets = evaluation_pairs(task, args.episodes, args.seed)  # as rl.evaluate draws them
        if args.dry_run:
            if method == "blop":
                raise UsageError("--dry-run shows the align plan's moves; blop's agent has no dry run here")
            from bluesky.simulators import summarize_plan

            aligner = make_aligner(method, beamline, args.agent)
            print(f"dry run of {method} towards target {np.round(targets[0], 4).tolist()}, from the nominal:")
            summarize_plan(align(aligner, sim.motors, sim.camera, targets[0], args.epsilon, args.max_steps))
            return 0
        engine = RunEngine({}, call_returns_result=True)
        successes, steps = [], []
        for i in range(args.episodes):
            sim.move_to(starts[i])
            if method == "blop":
                best = run_blop(engine, sim, targets[i], args.max_steps, starts[i])
                successes.append(best <= args.epsilon)
                steps.append(args.max_steps)
                if not args.quiet:
                    print(f"episode {i}: blop best WMAE {best:.4f} mm after {args.max_steps} queries")
                continue
            aligner = make_aligner(method, beamline, args.agent)
            fixed = args.fixed_exposure or args.camera == "exact"  # the exact camera has no exposure to set
            control = None if fixed else AutoExposure(sim.camera.exposure_ms, low=0.01, high=1000.0)
            result = engine(
                align(aligner, sim.motors, sim.camera, targets[i], args.epsilon, args.max_steps, exposure=control),
                printer(args.quiet),
            )
            outcome = getattr(result, "plan_result")  # noqa: B009  (call_returns_result=True: a RunEngineResult)
            successes.append(bool(outcome["success"]))
            steps.append(outcome["steps"] if outcome["success"] else args.max_steps)
            if not args.quiet:
                print(f"episode {i}: {outcome['message']} (steps {outcome['steps']})")
    except OpticsTwinError as error:
        return error_exit(error)
    print(
        f"{args.episodes} episodes, {method}, camera {args.camera} (noise x{args.noise}): "
        f"coverage {np.mean(successes):.3f}, avg(k) {np.mean(steps):.2f} (epsilon {args.epsilon} mm)"
    )
    return 0 if all(successes) else 1


if __name__ == "__main__":
    sys.exit(main())
