"""Train the paper's attention agent on system1 for a few hundred steps, then evaluate it.

    python examples/train_a_small_agent.py

A run this short learns little: it shows the API (the real recipe: checkpoints/manifest.yaml, about
20 minutes). The run folder holds config.json, metrics.csv, best.pt and last.pt.
"""

import tempfile
from pathlib import Path

from rl.evaluate import main as evaluate
from rl.train import TrainConfig, train

with tempfile.TemporaryDirectory() as folder:
    config = TrainConfig(
        beamline="beamlines/system1.yaml",
        agent="attention",
        seed=0,
        total_steps=3000,
        num_envs=16,
        learning_starts=500,
        eval_every=1500,
        eval_episodes=20,
        buffer_episodes=500,
        run_dir=str(Path(folder) / "run"),
    )
    config.ddpg.hidden = 64
    run = train(config)
    print("run folder:", sorted(p.name for p in run.iterdir()))
    evaluate(
        [
            str(run / "best.pt"),
            "--episodes",
            "20",
            "--epsilon",
            "0.1",
            "--seed",
            "0",
            "--out",
            str(Path(folder) / "e.csv"),
        ]
    )
