"""What every aligner does, learned or not: given the measured spot, the motor positions and the target,
choose the next move; and the one episode loop that runs any of them with the paper's rules.

An :class:`Aligner` works on a batch of B episodes at once. ``reset`` gives it the episodes' first
measurement; each ``propose`` returns the next actions in [-1, 1] per DOF (a move of
``action * step`` mm or degrees, as the environment's action), and ``observe`` gives it what the
moves measured. It sees what a beamline would show: the measured states, the motor positions and
the targets, never the machine's internals.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from rl.env import AlignmentTask, wmae


class Aligner(Protocol):
    """Chooses moves for a batch of episodes; see the module docstring."""

    name: str

    def reset(self, task: AlignmentTask, dofs: np.ndarray, states: np.ndarray, targets: np.ndarray) -> None: ...

    def propose(self, active: np.ndarray) -> np.ndarray: ...

    def observe(self, active: np.ndarray, dofs: np.ndarray, states: np.ndarray, valid: np.ndarray) -> None: ...


class EpisodeResult:
    """Per-episode outcomes of :func:`run_aligner` and the paper's two metrics."""

    def __init__(
        self, success, steps, final_wmae, lost, history, attention=None, dofs=None, states=None, flux=None, last=None
    ):
        self.success, self.steps, self.final_wmae, self.lost = success, steps, final_wmae, lost
        self.last = last  # (n,) the last step that measured (an episode may stop early: success, loss, give-up)
        self.flux = flux  # (n, max_steps + 1) the flux (0-1) of each step's reading, NaN where none was read
        self.history = history  # (n, max_steps + 1) WMAE after each step (mm; held after the end, inf if lost)
        self.attention = attention  # (n, max_steps, D) or None
        self.dofs, self.states = dofs, states  # (n, max_steps + 1, D) and (n, max_steps + 1, 4) per step

    @property
    def coverage(self) -> float:
        return float(self.success.mean())

    @property
    def avg_k(self) -> float:
        return float(self.steps.mean())

    def summary(self) -> dict:
        return {
            "coverage": self.coverage,
            "avg_k": self.avg_k,
            "episodes": int(len(self.success)),
            "beam_lost": float(self.lost.mean()),
            "median_final_wmae": float(np.median(self.final_wmae)),
        }


def run_aligner(aligner: Aligner, task: AlignmentTask, pairs, max_steps: int, epsilon: float) -> EpisodeResult:
    """Run ``aligner`` on every (initial DOFs, initial states, targets) pair at once.

    An episode succeeds at the first step k <= max_steps whose WMAE to the target is <= epsilon (and,
    where the task has a :class:`~rl.tolerance.Tolerance`, whose every quantity is within it; k = 0 if
    the initial state already is); losing the beam ends it unsuccessfully, and so does an aligner's
    ``gave_up`` (a target it says cannot be reached: the episode stops there). Each step is one batched
    measurement of the episodes still running.
    """
    dofs, states, targets = (np.array(a, float) for a in pairs)
    n = len(dofs)
    aligner.reset(task, dofs.copy(), states.copy(), targets.copy())
    tolerance = getattr(task, "tolerance", None)

    def reached(errors, achieved, desired):
        ok = errors <= epsilon
        return ok & tolerance.within(achieved, desired) if tolerance is not None else ok

    done = reached(wmae(states, targets, task.beta), states, targets)
    success, steps = done.copy(), np.where(done, 0, max_steps)
    lost = np.zeros(n, bool)
    history = np.empty((n, max_steps + 1))
    history[:, 0] = wmae(states, targets, task.beta)
    dofs_path = np.repeat(dofs[:, None], max_steps + 1, axis=1)
    states_path = np.repeat(states[:, None], max_steps + 1, axis=1)
    flux_path = np.full((n, max_steps + 1), np.nan)  # the start's flux is not in the pairs
    last = np.zeros(n, int)
    attention = []
    for k in range(1, max_steps + 1):
        history[:, k] = history[:, k - 1]
        dofs_path[:, k], states_path[:, k] = dofs_path[:, k - 1], states_path[:, k - 1]
        flux_path[:, k] = flux_path[:, k - 1]
        active = ~done
        if not active.any():
            continue
        actions = np.asarray(aligner.propose(active), float)
        gave_up = getattr(aligner, "gave_up", None)  # an aligner that says the target cannot be reached stops
        if gave_up is not None and (gave_up & active).any():
            done[gave_up & active] = True
            active = ~done
            if not active.any():
                continue
        weights = getattr(aligner, "last_attention", None)
        if weights is not None:
            attention.append(weights)
        moved, _ = task.move(dofs[active], actions[active])
        new_states, valid = task.measure(moved)
        if task.last_flux is not None:  # the ray-tracing backends read it beside the spot
            flux_path[np.flatnonzero(active), k] = task.last_flux
        dofs[active], states[active] = moved, new_states
        aligner.observe(active, moved, new_states, valid)
        idx = np.flatnonzero(active)
        last[idx] = k
        lost[idx[~valid]] = True
        errors = np.where(valid, wmae(new_states, targets[active], task.beta), np.inf)
        history[idx, k] = errors
        dofs_path[idx, k], states_path[idx, k] = moved, new_states
        hit = reached(errors, new_states, targets[active]) & valid
        success[idx[hit]], steps[idx[hit]] = True, k
        done[idx[hit | ~valid]] = True
    final = np.where(lost, np.inf, wmae(states, targets, task.beta))
    weights = np.stack(attention, axis=1) if attention else None
    flux = flux_path if np.isfinite(flux_path).any() else None
    return EpisodeResult(success, steps, final, lost, history, weights, dofs_path, states_path, flux, last)
