"""Aligning with a model: the differentiable twin's Jacobian, corrected online from what each measurement shows.

:class:`ModelAligner` is what a beamline scientist with a simulation would do, made exact. Its model
is a :class:`~optics_twin.Beamline` (the nominal twin, a calibrated one, or any other), which need
not be the machine it runs on. At each step, for every episode at once:

1. it measures the mismatch between machine and model, ``e = s_measured - m(q)`` (the motor
   positions q are known, as a beamline's encoders report them), and, from each move, corrects a
   linear model of how that mismatch changes (a Broyden rank-one update of ``B``): its prediction of
   the machine near the best position measured so far, q*, is ``m(q') + e(q*) + B (q' - q*)``;
2. it solves for the motor positions whose *predicted* spot is the target, by Levenberg-Marquardt on
   the twin with Jacobians from autograd (a few iterations, adaptive damping), weighting the state
   errors as WMAE does and holding DOFs at their range limits (an active set); the damping keeps the
   move short (of the many positions that give the target spot, it picks one near q*). The model
   traces with an unbounded sensor, so its gradients exist even where the real camera's edge, or a
   machine that differs from the model, would cut the spot;
3. it moves at most one step per DOF towards that solution; a move whose predicted spot leaves the
   sensor (further out than the target itself) is halved until it does not, and after a measured
   loss it goes back to the last position where the beam was seen.

:class:`JacobianAligner` is the simpler practitioner's method used as a baseline row: one Jacobian
of the model at its nominal pose, damped least-squares steps, and a Broyden update of that Jacobian
after each measurement (no model solve).

DOF moves and ranges are mm and degrees; states mm.
"""

from __future__ import annotations

import numpy as np
import torch

from optics_twin.beamline import Beamline
from rl.env import AlignmentTask

STATE_WEIGHTS = np.array([0.5, 0.5, 1.0, 1.0])  # WMAE's weights (beta = 2)


def unbounded_sensor(model: Beamline) -> Beamline:
    """The model with a sensor large enough that no spot walks off it: its state and gradients stay
    defined where the real camera's edge (or a machine that differs from the model) would cut them."""
    detector = model.spec.detector.model_copy(update={"width": 1e4, "height": 1e4})
    spec = model.spec.model_copy(update={"detector": detector})
    return Beamline(spec, model.path)


def model_jacobian(model: Beamline, dofs: np.ndarray, n_rays: int | None = None):
    """The model's states (B, 4), valid (B,) and d state / d DOF (B, 4, D) at ``dofs`` (B, D), by autograd.

    Each configuration's state depends on its own DOFs only, so four backward passes (one per state
    component) give every row's Jacobian.
    """
    q = torch.as_tensor(np.asarray(dofs, float)).clone().requires_grad_(True)
    states, valid = model.state(q, n_rays=n_rays)
    rows = [torch.autograd.grad(states[:, c].sum(), q, retain_graph=c < 3)[0] for c in range(4)]
    return states.detach().numpy(), valid.numpy(), torch.stack(rows, dim=1).numpy()


def _cost(predicted, targets):
    return (((predicted - targets) * STATE_WEIGHTS) ** 2).sum(-1)


def _bounded_step(jac, residual, scale, damping, q, low, high):
    """A damped step that respects the ranges: DOFs at a limit that the step would push further out are
    held there, and the step is solved again with the others (one active-set pass)."""
    step = _damped_step(jac, residual, scale, damping)
    held = ((q <= low + 1e-12) & (step < 0)) | ((q >= high - 1e-12) & (step > 0))
    if held.any():
        step = _damped_step(jac * ~held[:, None, :], residual, scale, damping)
        step[held] = 0.0
    return np.clip(q + step, low, high)


def _damped_step(jac, residual, scale, damping):
    """Per episode, the step d minimising |W (J d + r)|^2 + damping |d / scale|^2 (batched normal equations);
    ``damping`` a number or one per episode."""
    w = STATE_WEIGHTS[None, :, None]
    js = jac * w * scale[None, None, :]  # in scaled DOF units
    rs = residual * STATE_WEIGHTS
    damping = np.broadcast_to(np.asarray(damping, float), (len(jac),))
    normal = np.einsum("bci,bcj->bij", js, js) + damping[:, None, None] * np.eye(jac.shape[-1])[None]
    rhs = -np.einsum("bci,bc->bi", js, rs)
    return np.linalg.solve(normal, rhs[..., None])[..., 0] * scale


class ModelAligner:
    """Model-based alignment through the differentiable twin; see the module docstring.

    Args:
        model: the beamline used as the model (must have the machine's DOFs, in the same order).
        iterations: Gauss-Newton iterations of each solve. damping: Levenberg-Marquardt damping, in
            units of (WMAE-weighted mm)^2 per (half-range)^2 of move.
        broyden: correct the model's slopes from the measured moves. n_rays: rays per model trace.
    """

    name = "model (twin, LM + online correction)"

    def __init__(
        self,
        model: Beamline,
        iterations: int = 6,
        damping: float = 1e-3,
        broyden: bool = True,
        n_rays: int | None = None,
    ):
        self.iterations, self.damping, self.broyden, self.n_rays = iterations, damping, broyden, n_rays
        self.sensor = np.array([model.detector.width, model.detector.height]) / 2
        self.model = unbounded_sensor(model)

    def reset(self, task: AlignmentTask, dofs, states, targets) -> None:
        if self.model.dof_names != task.backend.beamline.dof_names:
            raise ValueError("the model's DOFs are not the machine's")
        self.task, self.targets = task, targets
        self.low, self.high, self.step = task.low, task.high, task.steps_per_action
        self.scale = 0.5 * (self.high - self.low)
        n, d = dofs.shape
        self.dofs, self.states = dofs.copy(), states.copy()
        self.good_dofs = dofs.copy()  # last position where the beam was seen
        self.lost = np.zeros(n, bool)
        self.correction = np.zeros((n, 4, d))  # B: d (machine - model) / d DOF
        model_states, _ = self.model.state(dofs, n_rays=self.n_rays)
        self.mismatch = states - model_states  # e at the current position
        self.cost = _cost(states, targets)  # the best (weighted squared) error measured so far
        self.anchor = dofs.copy()  # where predictions start from: the best position measured so far
        self.anchor_mismatch = self.mismatch.copy()

    def _predicted(self, idx, q):
        """Predicted machine states at positions q (m, D) for episodes idx, with their model Jacobians."""
        s, valid, jac = model_jacobian(self.model, q, self.n_rays)
        offset = q - self.anchor[idx]
        correction = self.correction[idx]
        return s + self.anchor_mismatch[idx] + np.einsum("bcd,bd->bc", correction, offset), valid, jac + correction

    def propose(self, active: np.ndarray) -> np.ndarray:
        actions = np.zeros_like(self.dofs)
        back = active & self.lost
        actions[back] = np.clip((self.good_dofs[back] - self.dofs[back]) / self.step, -1.0, 1.0)
        idx = np.flatnonzero(active & ~self.lost)
        if len(idx) == 0:
            return actions
        start = self.anchor[idx]
        q = start.copy()
        damping = np.full(len(idx), self.damping)
        predicted, valid, jac = self._predicted(idx, q)
        cost = _cost(predicted, self.targets[idx])
        first = None
        for _ in range(self.iterations):  # Levenberg-Marquardt: solve predicted(q) = target near where we stand
            trial = _bounded_step(jac, predicted - self.targets[idx], self.scale, damping, q, self.low, self.high)
            first = trial if first is None else first
            trial_predicted, trial_valid, trial_jac = self._predicted(idx, trial)
            trial_cost = np.where(trial_valid, _cost(trial_predicted, self.targets[idx]), np.inf)
            better = trial_cost < cost
            q[better], cost[better], predicted[better], jac[better] = (
                trial[better],
                trial_cost[better],
                trial_predicted[better],
                trial_jac[better],
            )
            damping = np.where(better, damping * 0.3, damping * 10.0)
        stuck = (q == start).all(1)  # the model found no better point: take its first Gauss-Newton step anyway
        q[stuck] = first[stuck]
        move = np.clip(q - start, -self.step, self.step)
        for _ in range(4):  # shrink a move the model predicts would take the spot off the sensor
            predicted, valid, _ = self._predicted(idx, start + move)
            allowed = np.maximum(self.sensor, np.abs(self.targets[idx, :2]) + 0.05)  # never beyond the target
            keeps = valid & (np.abs(predicted[:, :2]) <= allowed).all(1)
            if keeps.all():
                break
            move[~keeps] *= 0.5
        actions[idx] = np.clip((start + move - self.dofs[idx]) / self.step, -1.0, 1.0)
        return actions

    def observe(self, active, dofs, states, valid) -> None:
        idx = np.flatnonzero(active)
        seen = idx[valid]
        previous_dofs = self.dofs[seen].copy()
        previous_mismatch = self.mismatch[seen].copy()
        self.dofs[idx] = dofs
        self.states[idx] = np.where(valid[:, None], states, 0.0)
        self.lost[idx] = ~valid
        self.good_dofs[seen] = dofs[valid]
        if len(seen) == 0:
            return
        model_states, model_valid = self.model.state(dofs[valid], n_rays=self.n_rays)
        mismatch = np.where(model_valid[:, None], states[valid] - model_states, previous_mismatch)
        if self.broyden:
            dq = dofs[valid] - previous_dofs
            de = mismatch - previous_mismatch
            norm = (dq * dq).sum(1)
            moved = ((dq / self.scale) ** 2).sum(1) > 1e-6  # a tiny move says nothing reliable about slopes
            update = de - np.einsum("bcd,bd->bc", self.correction[seen], dq)
            self.correction[seen[moved]] += (
                update[moved][:, :, None] * dq[moved][:, None, :] / norm[moved][:, None, None]
            )
        self.mismatch[seen] = mismatch
        cost = _cost(states[valid], self.targets[seen])
        improved = cost <= self.cost[seen]
        take = seen[improved]
        self.anchor[take], self.anchor_mismatch[take], self.cost[take] = (
            dofs[valid][improved],
            mismatch[improved],
            cost[improved],
        )


class JacobianAligner:
    """The practitioner's baseline: the model's Jacobian at its nominal pose, damped least-squares steps
    weighted like WMAE and clipped to one step per DOF, and a Broyden rank-one update after each move."""

    name = "LM + Broyden, nominal Jacobian"

    def __init__(self, model: Beamline, damping: float = 1e-3, n_rays: int | None = None):
        self.model, self.damping, self.n_rays = model, damping, n_rays

    def reset(self, task: AlignmentTask, dofs, states, targets) -> None:
        self.task, self.targets = task, targets
        self.step, self.scale = task.steps_per_action, 0.5 * (task.high - task.low)
        _, _, jac = model_jacobian(self.model, np.zeros((1, dofs.shape[1])), self.n_rays)
        self.jac = np.repeat(jac, len(dofs), axis=0)
        self.dofs, self.states = dofs.copy(), states.copy()

    def propose(self, active: np.ndarray) -> np.ndarray:
        move = _damped_step(self.jac, self.states - self.targets, self.scale, self.damping)
        return np.clip(move / self.step, -1.0, 1.0) * active[:, None]

    def observe(self, active, dofs, states, valid) -> None:
        idx = np.flatnonzero(active)
        seen = idx[valid]
        dq = dofs[valid] - self.dofs[seen]
        ds = states[valid] - self.states[seen]
        norm = (dq * dq).sum(1)
        moved = norm > 1e-18
        update = ds - np.einsum("bcd,bd->bc", self.jac[seen], dq)
        self.jac[seen[moved]] += update[moved][:, :, None] * dq[moved][:, None, :] / norm[moved][:, None, None]
        self.dofs[idx], self.states[seen] = dofs, states[valid]
