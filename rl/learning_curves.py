"""Learning curves of training runs, drawn from their run folders (``metrics.csv`` and ``config.json``).

:func:`plot_learning_curves` draws runs side by side (a run's own ``learning_curve.png``, comparisons);
:func:`plot_sweep_curves` every trial of a sweep, coloured by recipe. Both read the same rows
(:func:`rl.run_folder.metric_rows`): the evaluation coverage at each selection point against environment
steps, and the training success the progress bar showed.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from optics_twin.checkpoint_io import atomic_write
from rl.run_folder import metric_rows


def _axes(size=(7, 4)):
    from matplotlib.figure import Figure  # drawn straight to a file: no pyplot, no backend switched

    fig = Figure(figsize=size)
    return fig, fig.subplots()


def _save(fig, ax, path: Path, title: str, ylabel: str, legend_size: int) -> Path:
    ax.set_xlabel("environment steps")
    ax.set_ylabel(ylabel)
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=legend_size, loc="lower right")
    ax.set_title(title)
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=120))  # whole or not at all
    return path


def _evaluations(rows: list[dict]) -> tuple[list[int], list[float]]:
    evaluations = [r for r in rows if r["kind"] == "eval" and r.get("coverage")]
    return [int(r["step"]) for r in evaluations], [float(r["coverage"]) for r in evaluations]


def run_label(config: dict) -> str:
    """The actor, the seed, and the noise and training eps where they differ from the defaults (the paper's)."""
    from rl.agents import DDPGConfig
    from rl.train import TrainConfig

    parts = [config["agent"], f"seed {config['seed']}"]
    if not config["ddpg"].get("clip_target"):
        parts.append("no target clip")
    if config["ddpg"].get("sigma", DDPGConfig.sigma) != DDPGConfig.sigma:
        parts.append(f"sigma {config['ddpg']['sigma']}")
    if config.get("epsilon", TrainConfig.epsilon) != TrainConfig.epsilon:
        parts.append(f"train eps {config['epsilon']}")
    if config.get("randomize"):
        parts.append(f"DR {Path(config['randomize']).stem}")
    if config["ddpg"].get("goal_error"):
        parts.append("goal error")
    if config.get("camera_scale", 1.0) != 1.0:
        parts.append(f"camera x{config['camera_scale']:g}")
    return ", ".join(parts)


def plot_learning_curves(
    run_dirs: list[Path], path: Path, title: str | None = None, labels: list[str] | None = None
) -> Path:
    """Evaluation coverage (markers) and smoothed training success against environment steps, per run;
    ``labels`` name the runs (default: :func:`run_label`)."""
    import matplotlib

    fig, ax = _axes()
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (run_dir, color) in enumerate(zip(run_dirs, colors, strict=False)):
        rows = metric_rows(Path(run_dir) / "metrics.csv")
        config = json.loads((Path(run_dir) / "config.json").read_text())
        label = labels[i] if labels else run_label(config)
        train_rows = [r for r in rows if r["kind"] == "train" and r["success"] != ""]
        if train_rows:
            steps = np.array([int(r["step"]) for r in train_rows])
            success = np.array([float(r["success"]) for r in train_rows])
            window = max(1, len(success) // 30)
            smooth = np.convolve(success, np.ones(window) / window, mode="valid")
            ax.plot(steps[window - 1 :], smooth, color=color, lw=0.8, alpha=0.5)
        ax.plot(
            *_evaluations(rows),
            "o-",
            color=color,
            ms=3,
            label=f"{label}: eval coverage (eps {config['eval_epsilon']}, {config['eval_max_steps']} steps)",
        )
    ax.plot([], [], color="0.5", lw=0.8, alpha=0.5, label="training success (at its run's training eps), smoothed")
    return _save(fig, ax, path, title or Path(run_dirs[0]).name, "fraction", 8)


def plot_learning_curve(run_dir: Path) -> Path:
    """The run's own learning curve, ``learning_curve.png`` in its directory."""
    return plot_learning_curves([run_dir], Path(run_dir) / "learning_curve.png")


def plot_sweep_curves(trials: dict[str, list[Path]], path: Path, name: str) -> Path:
    """Every trial's selection coverage against its steps, one colour per recipe (``trials``: recipe ->
    run folders); a trial that has not written metrics yet is left out."""
    fig, ax = _axes()
    for i, (recipe, run_dirs) in enumerate(trials.items()):
        colour = f"C{i % 10}"
        for run_dir in run_dirs:
            metrics = Path(run_dir) / "metrics.csv"
            if metrics.is_file():
                ax.plot(*_evaluations(metric_rows(metrics)), color=colour, alpha=0.8, lw=1)
        ax.plot([], [], color=colour, label=recipe)
    return _save(fig, ax, path, f"sweep {name}: every trial", "selection coverage", 7)
