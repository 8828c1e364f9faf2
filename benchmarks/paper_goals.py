"""How many of the paper's own goals can be reached at all: a bound on any method's Table 1 coverage.

    python -m benchmarks.paper_goals                       # both systems, about 5 minutes on one core

The paper's published code (github.com/sygogo/alignment_beamlines_rl, ``src/searcher/BeamEnv.py``) draws
an episode's goal as four independent uniforms, one per state component, in the box [min, max] of its
samples' states (``a`` and ``b`` from 0, because the rows where the beam was lost are zeros), and adds each
action to the DOFs without clipping them to their ranges. Our pairs (docs/benchmark.md) take the target as
the spot of another configuration inside the ranges, so every one is reachable.

For ``--goals`` of the paper's goals this prints the fraction within WMAE epsilon (mm) of the best state
any DOF vector gives (Adam from ``--starts`` random starts on the network, the DOFs held inside ``spread``
times their box about its centre), in two environments:

* ``ours``: ``checkpoints/surrogates/<system>_zemax.pt``, which regresses only spots and calls the rest lost;
  its row gives the fraction reached by the regression heads and, in brackets, by a start whose end its
  "beam arrives" head accepts (what an episode in it can reach: elsewhere the beam is lost);
* ``paper's recipe``: the same samples fitted as the paper's code fits them (``optics_twin.surrogate fit
  --recipe paper --lr 1e-3 --batch-size 64 --epochs 400``: every row regressed, the lost rows' zeros too), a
  network that never says the beam is lost; fitted here (20 s), the same network as
  ``checkpoints/surrogates/system1_zemax_paper.pt`` for system1.

A method's coverage at epsilon cannot exceed the reachable fraction of its environment. Units: states and
WMAE mm; DOFs mm and degrees.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from optics_twin import cli
from optics_twin.beamline import load as load_beamline
from optics_twin.surrogate import FitConfig, Surrogate, dataset_samples, fit
from optics_twin.surrogate import load as load_surrogate
from rl.env import box_goals

EPSILONS = (0.05, 0.1)
SPREADS = (1.0, 3.0)
REFERENCE = Path("data/reference")
CHECKPOINTS = Path("checkpoints/surrogates")


def least_wmae(state_of, n_dofs: int, goals: np.ndarray, spread: float, starts: int, seed: int):
    """Per goal, the least WMAE (mm) of ``state_of(u)`` over ``u`` in [-spread, spread]^n_dofs (scaled DOFs), and
    the least over the starts whose end the network says the beam reaches (``state_of`` gives both)."""
    rng = np.random.default_rng(seed)
    target = torch.tensor(goals, dtype=torch.float32).repeat_interleave(starts, 0)
    u = torch.tensor(rng.uniform(-1, 1, (len(target), n_dofs)), dtype=torch.float32, requires_grad=True)
    optimiser = torch.optim.Adam([u], lr=0.05)

    def wmae() -> torch.Tensor:
        error = (state_of(spread * torch.clamp(u, -1, 1))[0] - target).abs()
        return error[:, :2].mean(-1) + 2 * error[:, 2:].mean(-1)

    for step in range(400):
        if step == 200:
            optimiser.param_groups[0]["lr"] = 0.01
        optimiser.zero_grad()
        wmae().sum().backward()
        optimiser.step()
    with torch.no_grad():
        errors = wmae().reshape(len(goals), starts)
        arrives = state_of(spread * torch.clamp(u, -1, 1))[1].reshape(len(goals), starts)
        return errors.min(1).values.numpy(), torch.where(arrives, errors, torch.inf).min(1).values.numpy()


def network(surrogate: Surrogate):
    """An MLP of the paper's environment as a function of DOFs scaled to [-1, 1] by its ranges, and the number
    of DOFs."""
    surrogate.net.requires_grad_(False)

    low, high = (torch.as_tensor(b, dtype=torch.float32) for b in (surrogate.dof_low, surrogate.dof_high))

    def state_of(u: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        states, logit = surrogate.heads_torch(low + (u + 1) / 2 * (high - low))
        return states, logit > 0

    return state_of, len(surrogate.dof_names)


def paper_recipe_network(system: str) -> Surrogate:
    """The system's Zemax samples fitted as the paper's code fits them (as ``optics_twin.surrogate fit
    --recipe paper --lr 1e-3 --batch-size 64 --epochs 400`` does)."""
    beamline = load_beamline(f"beamlines/{system}.yaml")
    dofs, states, valid, source = dataset_samples(REFERENCE / f"{system}_zemax.npz", beamline)
    return Surrogate(fit(dofs, states, valid, beamline, FitConfig.paper(), source))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--systems", nargs="+", default=["system1", "system2"], choices=["system1", "system2"])
    parser.add_argument("--goals", type=cli.int_range(1, 100_000), default=500, help="paper goals per system")
    parser.add_argument("--starts", type=cli.int_range(1, 1000), default=32, help="optimiser starts per goal")
    parser.add_argument("--seed", type=cli.seed, default=0, help="seed of the goals and starts")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    print("| system | environment | DOF box | " + " | ".join(f"reachable, eps {e}" for e in EPSILONS) + " | median |")
    print("|---|---|---|" + "---|" * (len(EPSILONS) + 1))
    for system in args.systems:
        states = np.load(REFERENCE / f"{system}_zemax.npz")["state"]
        goals = box_goals(np.random.default_rng(args.seed), states.min(0), states.max(0), args.goals)
        networks = {"ours": load_surrogate(CHECKPOINTS / f"{system}_zemax.pt"), "paper's recipe": None}
        for name, surrogate in networks.items():
            state_of, n_dofs = network(surrogate or paper_recipe_network(system))
            for spread in SPREADS:
                best, arrived = least_wmae(state_of, n_dofs, goals, spread, args.starts, args.seed)
                cells = " | ".join(
                    f"{np.mean(best <= e):.3f}" + (f" ({np.mean(arrived <= e):.3f})" if name == "ours" else "")
                    for e in EPSILONS
                )
                print(f"| {system} | {name} | x{spread:g} | {cells} | {np.median(best):.4f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
