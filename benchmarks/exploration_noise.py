"""How far DDPG's exploration noise alone moves the spot, against the precision the task asks for.

    python benchmarks/exploration_noise.py --beamline beamlines/system1.yaml --sigmas 0.1 0.05 0.02

A training action is the actor's plus Gaussian noise of standard deviation ``sigma`` (in units of the
action, whose 1 moves a DOF by its ``step``, mm or degrees). At uniform random DOFs this prints the WMAE
(mm) between the spot before and after one action of pure noise, and how often it stays within 0.03
and 0.05 mm. Where one noisy step moves the spot several epsilons, a training episode that reaches
epsilon cannot stay there and the replay buffer holds few precise moves (docs/agents.md).
"""

from __future__ import annotations

import sys

import numpy as np

from optics_twin import cli
from optics_twin.backends import RaytraceBackend
from optics_twin.beamline import load
from optics_twin.calibrate.errors import wmae
from optics_twin.errors import OpticsTwinError, error_exit


def noise_kicks(beamline, sigma: float, samples: int, seed: int) -> np.ndarray:
    """WMAE (mm) moved by one action of N(0, sigma) noise at ``samples`` random DOFs where the beam arrives."""
    backend = RaytraceBackend(beamline)
    low, high = beamline.dof_bounds
    rng = np.random.default_rng(seed)
    dofs = rng.uniform(low, high, (samples, len(low)))
    kicked = np.clip(dofs + rng.standard_normal(dofs.shape) * sigma * beamline.dof_steps, low, high)
    before, before_valid = backend.state(dofs)
    after, after_valid = backend.state(kicked)
    both = before_valid & after_valid
    return wmae(after[both], before[both])


def build_parser() -> cli.Parser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = cli.Parser(prog="python benchmarks/exploration_noise.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--beamline", default="beamlines/system1.yaml", help="beamline YAML")
    parser.add_argument(
        "--sigmas", type=cli.nonnegative_float, nargs="+", default=[0.1, 0.05, 0.02], help="noise (action units)"
    )
    parser.add_argument("--samples", type=cli.positive_int, default=400, help="random configurations")
    parser.add_argument("--seed", type=cli.seed, default=0, help="seed of the configurations and the noise")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        beamline = load(args.beamline)
    except OpticsTwinError as error:
        return error_exit(error)
    print(f"{beamline.name}: one action of exploration noise, {args.samples} random configurations, seed {args.seed}")
    print("| sigma | spot moved, median WMAE (mm) | 10th percentile | within 0.03 mm | within 0.05 mm |")
    print("|---|---|---|---|---|")
    for sigma in args.sigmas:
        moved = noise_kicks(beamline, sigma, args.samples, args.seed)
        print(
            f"| {sigma} | {np.median(moved):.3f} | {np.quantile(moved, 0.1):.3f} | {np.mean(moved < 0.03):.2f} "
            f"| {np.mean(moved < 0.05):.2f} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
