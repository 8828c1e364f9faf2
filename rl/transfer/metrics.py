"""The matrix's cells: its environments (columns), an agent or the model-based aligner run in one of them,
and the figures of each cell (the paper's first-hit coverage and avg(k), 'held' coverage, beam loss)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import torch

from optics_twin.backends import RaytraceBackend, SurrogateBackend
from optics_twin.beamline import Beamline, load
from optics_twin.errors import CheckpointError
from optics_twin.schema import BeamlineError
from rl.aligners.base import Aligner, run_aligner
from rl.aligners.guard import guarded
from rl.aligners.policy import PolicyAligner, PolicyView
from rl.checkpoints import load_agent
from rl.env import AlignmentTask
from rl.transfer.protocol import Paths

EPSILONS = (0.05, 0.1)
MAX_KS = (10, 50)
HOLD = 3  # readings in a row within epsilon for "held"


@dataclass
class Column:
    name: str
    task: AlignmentTask


def columns(paths: Paths, max_k: int, machine_kind: str = "mlp") -> list[Column]:
    """The three environments; ``machine_kind`` 'mlp' (the paper's MLP) or 'twin' (the machine-part twin)."""
    nominal = load(paths.beamline)
    calibrated = load(paths.calibrated)
    if machine_kind == "twin":
        traced = RaytraceBackend(load(paths.machine_twin))
        machine = Column("machine stand-in (twin)", AlignmentTask(traced, max_steps=max_k))
    else:  # a camera sees no spot off its sensor
        backend = SurrogateBackend(nominal, paths.machine, sensor_limits=True)
        machine = Column("machine stand-in", AlignmentTask(backend, max_steps=max_k))
    return [
        Column("nominal twin", AlignmentTask(RaytraceBackend(nominal), max_steps=max_k)),
        Column("calibrated twin", AlignmentTask(RaytraceBackend(calibrated), max_steps=max_k)),
        machine,
    ]


def cell_metrics(history: np.ndarray, lost: np.ndarray) -> dict:
    """Paper metrics (first hit), 'held' coverage and beam loss from WMAE histories (n, K + 1)."""
    out = {"beam_lost": float(lost.mean())}
    for eps in EPSILONS:
        within = history <= eps
        # episodes of max_k steps say nothing of a larger budget; shorter than all of them, score their own
        for k in [k for k in MAX_KS if k < history.shape[1]] or [history.shape[1] - 1]:
            reached = within[:, : k + 1]
            hit = reached.any(1)
            first = np.where(hit, reached.argmax(1), k)
            run = np.ones_like(within[:, : k + 1], dtype=int)
            for shift in range(1, HOLD):
                shifted = np.zeros_like(within[:, : k + 1])
                shifted[:, : k + 1 - shift] = within[:, shift : k + 1]
                run &= shifted
            held = (within[:, : k + 1] & run.astype(bool)).any(1)
            out[f"coverage_eps{eps}_k{k}"] = float(hit.mean())
            out[f"avg_k_eps{eps}_k{k}"] = float(first.mean())
            out[f"held_eps{eps}_k{k}"] = float(held.mean())
            out |= _loss_before_stop(history[:, : k + 1], hit, first, eps, k)
    return out


def _loss_before_stop(history: np.ndarray, hit, first, eps: float, k: int) -> dict:
    """Beam loss of an operator who stops at the first reading within ``eps`` (mm) or after ``k`` steps:
    the fraction of episodes that lost the beam before stopping, and of the steps taken that lost it.
    (The matrix's episodes run on after a hit; a loss after it is one such an operator never sees.)"""
    gone = ~np.isfinite(history)  # a lost beam reads inf from the step that lost it on
    lost_at = np.where(gone.any(1), gone.argmax(1), k + 1)
    before = gone.any(1) & ~hit  # a hit always comes before the loss: a lost beam never reads within eps
    steps = np.where(before, lost_at, first)  # an episode that never hit ran all k steps (first == k)
    return {
        f"lost_before_eps{eps}_k{k}": float(before.mean()),
        f"lost_per_step_eps{eps}_k{k}": float(before.sum() / max(1, steps.sum())),
    }


def evaluate_agent(
    checkpoint: str, column: Column, pairs, max_k: int, guard: Beamline | None = None, fallback: bool = False
) -> dict:
    """The agent's cell; with ``guard``, its moves pass a sensor guard with that model (rl.aligners.guard),
    with ``fallback`` one that falls back on the model-based aligner where it would hold the agent still."""
    agent, saved = load_agent(checkpoint)
    if saved["dof_names"] != column.task.backend.beamline.dof_names:
        raise CheckpointError(f"{checkpoint}: its DOFs are not {column.name}'s")
    aligner: Aligner = PolicyAligner(agent, PolicyView.of(saved["config"]))
    if guard is not None:
        aligner = guarded(aligner, guard, fallback=fallback)
    with torch.no_grad():
        result = run_aligner(aligner, column.task, pairs, max_k, 1e-12)
    return cell_metrics(result.history, result.lost)


def evaluate_model(model_path: str, column: Column, pairs, max_k: int) -> dict:
    """The model-based aligner (rl.aligners.ModelAligner) with the beamline at ``model_path`` as its model."""
    from rl.aligners.base import run_aligner
    from rl.aligners.model_based import ModelAligner

    model = load(model_path)
    if model.dof_names != column.task.backend.beamline.dof_names:
        raise BeamlineError(f"{model_path}: its DOFs are not {column.name}'s")
    result = run_aligner(ModelAligner(model), column.task, pairs, max_k, 1e-12)
    return cell_metrics(result.history, result.lost)


@functools.lru_cache(maxsize=4)
def cached_columns(system: str, calibration_samples: int, max_k: int, machine_kind: str) -> list[Column]:
    """A worker's environments, built once per process."""
    return columns(Paths(system, calibration_samples), max_k, machine_kind)


def matrix_cell(setting: tuple, column_index: int, seed: int, pairs, label: str, path: str, kind: str, guard, fallback):
    """One cell of the matrix, from plain values (a Ray worker rebuilds the environments, once per process):
    the agent at ``path`` (``kind`` "agent", with a sensor guard of the beamline ``guard`` where given) or
    the model-based aligner with the beamline at ``path`` as its model (``kind`` "model")."""
    max_k = setting[2]
    column = cached_columns(*setting)[column_index]
    if kind == "model":
        metrics = evaluate_model(path, column, pairs, max_k)
    else:
        metrics = evaluate_agent(path, column, pairs, max_k, load(guard) if guard else None, fallback)
    return {"agent": label, "environment": column.name, "seed": seed, **metrics}


def average_seeds(rows: list[dict]) -> list[dict]:
    """One row per (agent, environment): the mean over seeds of every metric."""
    merged: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        merged.setdefault((r["agent"], r["environment"]), []).append(r)
    out = []
    for (agent, env), group in merged.items():
        keys = [k for k in group[0] if k not in ("agent", "environment", "seed")]
        out.append(
            {
                "agent": agent,
                "environment": env,
                "seeds": len(group),
                **{k: float(np.mean([g[k] for g in group])) for k in keys},
            }
        )
    return out


def budgets(row: dict) -> list[int]:
    """The max(k) budgets a row was scored at (those within its episodes' length)."""
    return sorted({int(k.rsplit("_k", 1)[1]) for k in row if k.startswith("coverage_eps")})
