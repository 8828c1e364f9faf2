"""Align a beamline once and print every step: ``python -m rl.align --beamline beamlines/system1.yaml``.

    python -m rl.align --beamline beamlines/system1.yaml --method gradient --target 0.5,-0.3,0.12,0.10
    python -m rl.align --beamline beamlines/system1.yaml --backend surrogate \\
        --surrogate checkpoints/surrogates/system1_zemax.pt --model beamlines/system1.yaml --seed 3
    python -m rl.align --method agent --agent checkpoints/agents/system1_paper_recipe_attention.pt --seed 1

The machine is ``--backend`` on ``--beamline`` (the twin, or a surrogate standing in for the real
beamline); ``--model`` is the beamline file the model-based methods believe in (default the same one:
the matched case). The start is a random configuration (``--seed``) whose beam reaches the camera,
or ``--start`` offsets; the target a state ``--target cx,cy,a,b`` (mm) or, by default, the state of
another random configuration. Methods: ``gradient`` (the model-based aligner: the twin's Jacobian,
Levenberg-Marquardt, online corrections; :class:`rl.aligners.ModelAligner`), ``lm-broyden`` (one
Jacobian at the nominal pose, Broyden-corrected) and ``agent`` (a trained checkpoint). Stops when the
WMAE is within ``--epsilon`` (mm) or after ``--max-steps``; exit status 0 if aligned, 1 if not, 2 on
bad input. ``--guard`` vets each move with ``--model`` before the machine makes it (a move whose
predicted spot would leave the camera, less ``--guard-margin`` mm, is shortened; rl.aligners.guard).
"""

from __future__ import annotations

import json
import sys

import numpy as np

from optics_twin import cli
from optics_twin.backends import make_backend
from optics_twin.beamline import load
from optics_twin.errors import OpticsTwinError, UsageError, error_exit
from rl.aligners import ALIGNER_METHODS, make_aligner, run_aligner
from rl.aligners.guard import DEFAULT_MARGIN, check_guard_options, guarded
from rl.env import AlignmentTask, wmae
from rl.tolerance import Tolerance

METHODS = ALIGNER_METHODS


def state_argument(text: str) -> np.ndarray:
    """``cx,cy,a,b`` in mm: four finite numbers, semi-axes > 0."""
    parts = text.split(",")
    values = [cli.finite_float(p) for p in parts] if len(parts) == 4 else None
    if values is None or values[2] <= 0 or values[3] <= 0:
        raise cli.argparse.ArgumentTypeError(f"{text!r}: expected cx,cy,a,b in mm with a, b > 0")
    return np.array(values)


def offsets_argument(text: str) -> np.ndarray:
    return np.array([cli.finite_float(p) for p in text.split(",")])


def build_parser() -> cli.Parser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = cli.Parser(prog="python -m rl.align", description=__doc__.split("\n\n")[0])
    parser.add_argument("--beamline", default="beamlines/system1.yaml", help="beamline YAML of the machine")
    parser.add_argument("--backend", default="raytrace", choices=["raytrace", "surrogate"], help="the machine")
    parser.add_argument("--surrogate", type=cli.existing_file, help="surrogate checkpoint, for --backend surrogate")
    parser.add_argument("--model", help="beamline YAML the model-based methods use (default: --beamline)")
    parser.add_argument("--method", choices=METHODS, default="gradient", help="how to choose the moves")
    parser.add_argument("--agent", type=cli.existing_file, help="agent checkpoint, for --method agent")
    parser.add_argument("--target", type=state_argument, help="target state cx,cy,a,b (mm); default: random")
    parser.add_argument("--start", type=offsets_argument, help="start DOF offsets, comma-separated (mm, deg)")
    parser.add_argument("--seed", type=cli.seed, default=0, help="seed of the random start and target")
    parser.add_argument("--epsilon", type=cli.positive_float, default=0.05, help="success threshold on WMAE, mm")
    parser.add_argument(
        "--tolerance",
        type=Tolerance.parse,
        help="also required: a bound on each quantity, e.g. cx=0.002,cy=0.002,a=10%%,b=10%% (mm, or %% of the "
        "target's size; centre= and size= set two at once)",
    )
    parser.add_argument("--max-steps", type=cli.positive_int, default=10, help="moves allowed")
    parser.add_argument(
        "--guard",
        action="store_true",
        help="vet every move with --model first: one that would take the spot off the camera is shortened "
        "(rl.aligners.guard; for agents, whose training camera may see further than the machine's)",
    )
    parser.add_argument(
        "--guard-margin", type=cli.nonnegative_float, default=DEFAULT_MARGIN, help="mm kept inside the edge"
    )
    parser.add_argument(
        "--guard-fallback",
        action="store_true",
        help="with --guard: where the guard would hold the aligner still, take the model-based aligner's move",
    )
    parser.add_argument(
        "--allow-other-beamline",
        action="store_true",
        help="run an agent on a machine whose physics differs from its training beamline's (same DOFs): a warning",
    )
    parser.add_argument("--json", action="store_true", help="print the steps as one JSON object")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        backend = make_backend(args.backend, args.beamline, args.surrogate)
        model = load(args.model) if args.model else backend.beamline
        task = AlignmentTask(backend, epsilon=args.epsilon, max_steps=args.max_steps, tolerance=args.tolerance)
        options = {}
        if args.start is not None:
            if len(args.start) != task.n_dofs:
                raise UsageError(
                    f"--start: {len(args.start)} numbers for {task.n_dofs} DOFs {backend.beamline.dof_names}"
                )
            options["initial_dofs"] = args.start
        if args.target is not None:
            options["target_state"] = args.target
        try:
            pairs = task.initial(np.random.default_rng(args.seed), 1, options)
        except ValueError as error:
            raise UsageError(str(error)) from None
        aligner = make_aligner(args.method, model, args.agent, backend.beamline, args.allow_other_beamline)
        check_guard_options(args.guard, args.guard_fallback)
        if args.guard:
            aligner = guarded(aligner, model, args.guard_margin, args.guard_fallback)
        result = run_aligner(aligner, task, pairs, args.max_steps, args.epsilon)
    except OpticsTwinError as error:
        return error_exit(error)
    end = int(result.last[0])
    steps = [
        {
            "step": k,
            "dofs": result.dofs[0, k].round(6).tolist(),
            "state": result.states[0, k].round(6).tolist(),
            "wmae": float(result.history[0, k]),
        }
        for k in range(end + 1)
    ]
    gave_up = getattr(aligner, "gave_up", None)
    unreachable = bool(gave_up is not None and gave_up[0] and not result.success[0])
    report = {
        "unreachable": unreachable,
        "closest": aligner.closest[0].round(6).tolist() if unreachable else None,
        "method": aligner.name,
        "target": pairs[2][0].round(6).tolist(),
        "tolerance": args.tolerance.describe() if args.tolerance else None,
        "success": bool(result.success[0]),
        "beam_lost": bool(result.lost[0]),
        "steps": steps,
    }
    if args.json:
        print(json.dumps(report))
    else:
        print(
            f"{aligner.name} on {backend.beamline.name} ({args.backend}); target {np.round(pairs[2][0], 4).tolist()} mm"
        )
        for s in steps:
            wmae_text = "beam lost" if not np.isfinite(s["wmae"]) else f"WMAE {s['wmae']:.4f} mm"
            print(f"  step {s['step']:2d}: state {np.round(s['state'], 4).tolist()}  {wmae_text}")
        verdict = "aligned" if report["success"] else ("beam lost" if report["beam_lost"] else "not aligned")
        criteria = f"epsilon {args.epsilon} mm" + (f"; {args.tolerance.describe()}" if args.tolerance else "")
        print(f"{verdict} ({criteria}) after {steps[-1]['step']} of {args.max_steps} steps")
        if unreachable:
            print(
                f"the target cannot be reached: the model's closest spot is {np.round(aligner.closest[0], 5).tolist()} "
                f"mm (WMAE {float(wmae(aligner.closest[0], pairs[2][0])):.4g} mm from the target); stopped at step "
                f"{steps[-1]['step']}"
            )
        if not report["success"] and not report["beam_lost"]:
            final, target = np.array(steps[-1]["state"]), pairs[2][0]
            out = [f"WMAE {steps[-1]['wmae']:.4g} mm > epsilon"] if steps[-1]["wmae"] > args.epsilon else []
            if args.tolerance is not None and not args.tolerance.within(final, target)[0]:
                out.append(args.tolerance.misses(final, target))
            print("out: " + "; ".join(out))
    return 0 if report["success"] else 1


if __name__ == "__main__":
    sys.exit(main())
