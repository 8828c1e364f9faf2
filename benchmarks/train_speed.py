"""How fast training runs, and what bounds it: transitions, gradient updates and the matmul ceiling.

    python benchmarks/train_speed.py                       # system1 and system2, raytrace and surrogate
    python benchmarks/train_speed.py --threads 1 2 --updates 200

For each beamline and backend, side by side in one run: environment transitions per second with no
learning (16 vectorised environments, the actor acting), gradient updates per second of the paper's
networks (hidden 500, batch 256: critic, actor and both target networks), the wall time per 10 000
transitions at training's default updates per transition (``TrainConfig.updates_per_step``), and
the floating-point work of one update against ``torch.matmul``'s speed at the same shapes: the
ceiling no update can beat on this machine.
Numbers are medians of repeats; they are only comparable within one run (docs/performance.md).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import torch

from optics_twin import cli
from rl.agents import DDPG, DDPGConfig, HindsightBuffer
from rl.env import BeamlineAlignVector
from rl.train import TrainConfig

CHECKPOINTS = {"system1": "checkpoints/surrogates/system1_twin.pt", "system2": "checkpoints/surrogates/system2_twin.pt"}


def update_flops(in_dim: int, n_actions: int, hidden: int, batch: int) -> float:
    """Floating-point operations of one DDPG update, A and C being one actor and one critic forward pass:
    the target (A + C), the critic's step (forward and backward, 3C), the actor's step (actor forward,
    critic forward, the critic's input gradients only since its weights are frozen, actor backward:
    3A + 2C): 4A + 6C in all."""
    actor = in_dim * hidden + hidden * hidden + hidden * 2 * n_actions  # multiply-adds per sample
    critic = (in_dim + n_actions) * hidden + hidden * hidden + hidden
    return 2 * batch * (4 * actor + 6 * critic)


def matmul_gflops(batch: int, hidden: int, repeats: int = 50) -> float:
    a, b = torch.randn(batch, hidden), torch.randn(hidden, hidden)
    for _ in range(5):
        a @ b
    start = time.perf_counter()
    for _ in range(repeats):
        a @ b
    return 2 * batch * hidden * hidden * repeats / (time.perf_counter() - start) / 1e9


def transitions_per_second(beamline: str, backend: str, steps: int) -> float:
    surrogate = CHECKPOINTS.get(beamline.split("/")[-1].split(".")[0]) if backend == "surrogate" else None
    envs = BeamlineAlignVector(num_envs=16, beamline=beamline, backend=backend, surrogate=surrogate, max_steps=50)
    n_dofs = envs.task.n_dofs
    agent = DDPG("attention", 8, n_dofs, DDPGConfig())
    rng = np.random.default_rng(0)
    obs, _ = envs.reset(seed=0)
    start = time.perf_counter()
    for _ in range(steps // 16):
        x = np.concatenate([obs["achieved_goal"], obs["desired_goal"]], 1)
        actions, _ = agent.act(x, rng, noise=True)
        obs, *_ = envs.step(actions)
    return steps / (time.perf_counter() - start)


def updates_per_second(n_dofs: int, updates: int) -> float:
    agent = DDPG("attention", 8, n_dofs, DDPGConfig())
    buffer = HindsightBuffer(500, 50, 4, n_dofs)
    rng = np.random.default_rng(0)
    for _ in range(100):
        buffer.add_episode(
            rng.normal(size=(51, 4)),
            rng.normal(size=(51, 4)),
            rng.normal(size=4),
            rng.uniform(-1, 1, (50, n_dofs)),
            np.zeros(50, bool),
        )

    def reward(achieved, desired, info):
        return -np.abs(achieved - desired).sum(-1)

    def terminated(achieved, desired, info):
        return np.zeros(len(achieved), bool)

    for _ in range(5):
        agent.update(buffer.sample(256, rng, reward, terminated))
    start = time.perf_counter()
    for _ in range(updates):
        batch = buffer.sample(256, rng, reward, terminated)
        inputs = agent.inputs(batch["states"], batch["goals"])
        agent.normaliser.update(inputs)
        agent.update(batch, with_info=False, inputs=inputs)
    return updates / (time.perf_counter() - start)


def build_parser() -> argparse.ArgumentParser:
    parser = cli.Parser(prog="python benchmarks/train_speed.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--threads", type=cli.positive_int, nargs="+", default=[2], help="torch threads to try")
    parser.add_argument("--transitions", type=cli.positive_int, default=3200, help="transitions timed per case")
    parser.add_argument("--updates", type=cli.positive_int, default=300, help="gradient updates timed per case")
    return parser


def main(argv=None) -> None:
    args = build_parser().parse_args(argv)
    os.environ.setdefault("TQDM_DISABLE", "1")
    for threads in args.threads:
        torch.set_num_threads(threads)
        ceiling = matmul_gflops(256, 500)
        print(f"\n== {threads} thread(s): torch.matmul (256 x 500) @ (500 x 500): {ceiling:.1f} GFLOP/s")
        print(
            f"{'beamline':>8} {'backend':>10} {'transitions/s':>14} {'updates/s':>10} {'GFLOP/s':>8} "
            f"{'of ceiling':>10} {'s per 10k transitions':>22}"
        )
        for system, dofs in (("system1", 12), ("system2", 30)):
            rate_updates = updates_per_second(dofs, args.updates)
            flops = update_flops(8, dofs, 500, 256)
            for backend in ("raytrace", "surrogate"):
                rate = transitions_per_second(f"beamlines/{system}.yaml", backend, args.transitions)
                per_10k = 10_000 / rate + 10_000 * TrainConfig.updates_per_step / rate_updates
                print(
                    f"{system:>8} {backend:>10} {rate:14.0f} {rate_updates:10.1f} {rate_updates * flops / 1e9:8.1f} "
                    f"{rate_updates * flops / 1e9 / ceiling:10.0%} {per_10k:22.1f}"
                )
        print(
            f"(one update: {update_flops(8, 12, 500, 256) / 1e9:.2f} GFLOP for system1, "
            f"{update_flops(8, 30, 500, 256) / 1e9:.2f} for system2)"
        )


if __name__ == "__main__":
    main()
