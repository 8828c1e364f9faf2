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
   move short (of the many positions that give the target spot, it picks one near q*). Where that
   solve ends in a local minimum (the predicted spot still misses the target: with 12 or 30 DOFs
   and range limits, the semi-axes have several) and the model has so far predicted every
   measurement to within 5 um, it is solved again from a few random starts around q* and the nearest
   position that does reach the target is kept: model evaluations cost no beam. (A model that has
   been wrong is not trusted that far from what was measured: it would jump between branches.)
   The model reads a spot on the camera's edge as the camera does (clipped moments); where the
   camera would see nothing, it traces with an unbounded sensor, so its gradients still exist where
   the real camera's edge, or a machine that differs from the model, would cut the spot;
   Where a model that has predicted every measurement finds, restarts included, nothing better than
   where the motors stand, the target is beyond what the optics make: ``gave_up`` says so (the episode
   loop stops there) and ``closest`` is the nearest spot the model can make;
3. it moves towards that solution by at most one step per DOF, and by less inside a trust region
   that halves after a move that made the spot worse and doubles (to one step) after one that did
   at least half of what the model promised; until the model has proven right, a target on the
   sensor within 0.05 mm of its edge is aimed 0.05 mm inside it; a move whose predicted spot leaves the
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
from optics_twin.camera_view import CameraView
from rl.env import AlignmentTask, wmae

STATE_WEIGHTS = np.array([0.5, 0.5, 1.0, 1.0])  # WMAE's weights (beta = 2)
SOLVED_COST = 1e-6  # a solve whose predicted weighted squared error is below this reaches the target (~1 um)
RESTART_COST = 1e-4  # ... and one that ends above this (~10 um) is taken for a local minimum and solved again,
FAITHFUL_WMAE = 0.005  # if every measurement so far was within this (mm) of the model's prediction: far from
# the positions measured, only a model that has been right can be trusted (a wrong one jumps between branches)
EDGE_MARGIN = 0.05  # mm: how far inside the sensor's edge an unproven model aims
MIN_RADIUS = 1 / 16  # the trust region never shrinks below this fraction of a step


def model_jacobian(model: Beamline, dofs: np.ndarray, n_rays: int | None = None):
    """The model's states (B, 4), valid (B,) and d state / d DOF (B, 4, D) at ``dofs`` (B, D), by autograd.

    Each configuration's state depends on its own DOFs only, so four backward passes (one per state
    component) give every row's Jacobian. Works inside ``torch.no_grad()`` too (as evaluations run).
    """
    return jacobian_of(lambda q: model.state(q, n_rays=n_rays), dofs)


def jacobian_of(states_of, dofs: np.ndarray):
    """:func:`model_jacobian` of any reading ``states_of``: a function from a (B, D) DOF tensor (mm,
    degrees) to differentiable ``(states (B, 4), valid (B,))`` in which row b depends on row b alone."""
    with torch.enable_grad():
        q = torch.as_tensor(np.asarray(dofs, float)).clone().requires_grad_(True)
        states, valid = states_of(q)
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
        restarts: random starts of a solve that ended short of the target, spread ``restart_spread``
            DOF half-ranges (uniform) around where the solve started. seed: their generator.
    """

    name = "model (twin, LM + online correction)"

    def __init__(
        self,
        model: Beamline,
        iterations: int = 6,
        damping: float = 1e-3,
        broyden: bool = True,
        n_rays: int | None = None,
        restarts: int = 8,
        restart_spread: float = 0.5,
        seed: int = 0,
    ):
        self.iterations, self.damping, self.broyden, self.n_rays = iterations, damping, broyden, n_rays
        self.restarts, self.restart_spread = restarts, restart_spread
        self.rng = np.random.default_rng(seed)
        self.sensor = np.array([model.detector.width, model.detector.height]) / 2
        # each trace of the unbounded model is read twice: through the real camera (a spot on its edge reads as
        # the camera reads it) and unbounded
        self.view = CameraView.unbounded(model)

    def reset(self, task: AlignmentTask, dofs, states, targets) -> None:
        if self.view.dof_names != task.backend.beamline.dof_names:
            raise ValueError("the model's DOFs are not the machine's")
        self.task, self.targets = task, targets
        self.low, self.high, self.step = task.low, task.high, task.steps_per_action
        self.scale = 0.5 * (self.high - self.low)
        n, d = dofs.shape
        self.dofs, self.states = dofs.copy(), states.copy()
        self.good_dofs = dofs.copy()  # last position where the beam was seen
        self.lost = np.zeros(n, bool)
        self.correction = np.zeros((n, 4, d))  # B: d (machine - model) / d DOF
        self.mismatch = states - self._model_states(dofs)[0]  # e at the current position
        self.cost = _cost(states, targets)  # the best (weighted squared) error measured so far
        self.radius = np.ones(n)  # trust region: the longest move, in steps per DOF
        self.predicted = np.zeros((n, 4))  # what the model expected of the last proposed move
        self.model_error = np.full(n, np.inf)  # the worst WMAE (mm) between a measurement and its prediction
        self.proposed = np.zeros(n, bool)  # the last move came from a model solve (not a return after a loss)
        self.before = np.zeros(n)  # the measured cost where that move started
        self.goal = np.full((n, d), np.nan)  # the last solve's answer: a restart refines it before it looks elsewhere
        self.anchor = dofs.copy()  # where predictions start from: the best position measured so far
        self.anchor_mismatch = self.mismatch.copy()
        self.gave_up = np.zeros(n, bool)  # the model says the target cannot be reached (a plateau): stop
        self.closest = np.full((n, 4), np.nan)  # ... and the nearest spot it can make (mm)

    def _near_edge(self, states):
        """Rows whose (unbounded) spot reaches within two semi-axes of the sensor's edge."""
        return (np.abs(states[:, :2]) + 2.0 * states[:, 2:] > self.sensor).any(1)

    def _read(self, q: torch.Tensor):
        """The model's reading at q (m, D) and where it has one: the camera's near the sensor's edge where
        it sees the beam, else the unbounded trace (one trace read both ways; differentiable in q)."""
        reading = self.view.read(q, n_rays=self.n_rays)
        s = reading.wide
        use = torch.as_tensor(self._near_edge(s.detach().cpu().numpy()), device=s.device) & reading.on_sensor
        return torch.where(use[:, None], reading.seen, s), reading.arrived

    def _model_states(self, q):
        """:meth:`_read` at q (m, D), numpy in and out."""
        with torch.no_grad():
            s, valid = self._read(torch.as_tensor(np.asarray(q, float)))
        return s.numpy(), valid.numpy()

    def _model_jacobian(self, q):
        """:func:`model_jacobian` of the model as :meth:`_model_states` reads it."""
        return jacobian_of(self._read, q)

    def _predicted(self, idx, q, jacobian=True):
        """Predicted machine states at positions q (m, D) for episodes idx, with their model Jacobians
        (None without ``jacobian``: no backward passes)."""
        if jacobian:
            s, valid, jac = self._model_jacobian(q)
        else:
            (s, valid), jac = self._model_states(q), None
        offset = q - self.anchor[idx]
        correction = self.correction[idx]
        predicted = s + self.anchor_mismatch[idx] + np.einsum("bcd,bd->bc", correction, offset)
        return predicted, valid, (jac + correction if jacobian else None)

    def propose(self, active: np.ndarray) -> np.ndarray:
        actions = np.zeros_like(self.dofs)
        back = active & self.lost
        actions[back] = np.clip((self.good_dofs[back] - self.dofs[back]) / self.step, -1.0, 1.0)
        idx = np.flatnonzero(active & ~self.lost)
        if len(idx) == 0:
            return actions
        # a model that has been right can plan from where the motors stand (through positions worse than q*)
        faithful = self.model_error[idx] <= FAITHFUL_WMAE
        start = np.where(faithful[:, None], self.dofs[idx], self.anchor[idx])
        self.before[idx] = np.where(faithful, _cost(self.states[idx], self.targets[idx]), self.cost[idx])
        # until the model has proven right, aim edge targets a margin inside the sensor: a wrong model
        # aiming at a spot 0.02 mm from the edge walks it off (a 0.05 mm margin costs at most 0.025 mm of WMAE)
        aim = self.targets[idx].copy()
        inside = self.sensor - EDGE_MARGIN
        centre = aim[:, :2]
        pull = ~faithful[:, None] & (np.abs(centre) > inside) & (np.abs(centre) <= self.sensor)  # on the sensor
        aim[:, :2] = np.where(pull, np.clip(centre, -inside, inside), centre)
        q, cost, first = self._solve(idx, start.copy(), aim)
        stuck = (q == start).all(1)  # the model found no better point: take its first Gauss-Newton step anyway
        q[stuck] = first[stuck]
        # a local minimum (or a faithful model that finds nothing better than where the motors stand): solve
        # again from random starts around q*
        stalled = faithful & (cost > SOLVED_COST) & (self.before[idx] <= 1.05 * cost + 1e-12)
        short = np.flatnonzero(((cost > RESTART_COST) & faithful) | stalled)
        if self.restarts and len(short):
            q[short], cost[short] = self._restart(idx[short], start[short], q[short], cost[short])
        # a target the optics cannot make: a model that has predicted every measurement finds nothing better,
        # from its restarts too, than where the motors already stand (within 5 % of its cost): say so and stop
        plateau = faithful & (cost > SOLVED_COST) & (self.before[idx] <= 1.05 * cost + 1e-12)
        if plateau.any():
            self.gave_up[idx[plateau]] = True
            self.closest[idx[plateau]] = self._predicted(idx[plateau], q[plateau], jacobian=False)[0]
        self.goal[idx] = q
        move = np.clip(q - start, -self.step, self.step)
        move /= np.maximum(np.abs(move / self.step).max(1) / self.radius[idx], 1.0)[:, None]  # the trust region
        for _ in range(4):  # shrink a move the model predicts would take the spot off the sensor
            predicted, valid, _ = self._predicted(idx, start + move, jacobian=False)
            allowed = np.maximum(self.sensor, np.abs(self.targets[idx, :2]) + 0.05)  # never beyond the target
            keeps = valid & (np.abs(predicted[:, :2]) <= allowed).all(1)
            if keeps.all():
                break
            move[~keeps] *= 0.5
        self.predicted[idx] = np.where(valid[:, None], predicted, np.inf)
        self.proposed[idx] = True
        actions[idx] = np.clip((start + move - self.dofs[idx]) / self.step, -1.0, 1.0)
        return actions

    def _solve(self, idx, q, targets, iterations=None):
        """Levenberg-Marquardt from q (m, D) towards ``targets`` (m, 4) for episodes idx: the solution, its
        predicted cost, first step."""
        damping = np.full(len(idx), self.damping)
        predicted, valid, jac = self._predicted(idx, q)
        cost = np.where(valid, _cost(predicted, targets), np.inf)
        first = None
        for _ in range(iterations or self.iterations):
            trial = _bounded_step(jac, predicted - targets, self.scale, damping, q, self.low, self.high)
            first = trial if first is None else first
            trial_predicted, trial_valid, trial_jac = self._predicted(idx, trial)
            trial_cost = np.where(trial_valid, _cost(trial_predicted, targets), np.inf)
            better = trial_cost < cost
            q[better], cost[better], predicted[better], jac[better] = (
                trial[better],
                trial_cost[better],
                trial_predicted[better],
                trial_jac[better],
            )
            damping = np.where(better, damping * 0.3, damping * 10.0)
        return q, cost, first

    def _restart(self, idx, start, q, cost):
        """Solves from ``restarts`` random starts around ``start`` for episodes idx (batched); per episode,
        the nearest solution that reaches the target, else the lowest predicted cost (``q`` if none is lower)."""
        r, m = self.restarts, len(idx)
        spread = self.restart_spread * self.scale
        starts = start[None] + self.rng.uniform(-1.0, 1.0, (r, m, start.shape[1])) * spread
        starts[0] = np.where(np.isfinite(self.goal[idx]), self.goal[idx], starts[0])  # the last solve's answer
        starts = np.clip(starts, self.low, self.high).reshape(r * m, -1)
        tried, tried_cost, _ = self._solve(
            np.tile(idx, r), starts, np.tile(self.targets[idx], (r, 1)), 2 * self.iterations
        )
        candidates = np.concatenate([q[None], tried.reshape(r, m, -1)])  # (r + 1, m, D)
        costs = np.concatenate([cost[None], tried_cost.reshape(r, m)])
        distance = (((candidates - start[None]) / self.scale) ** 2).sum(-1)
        score = np.where(costs <= SOLVED_COST, distance, np.inf)
        pick = np.where(np.isfinite(score).any(0), score.argmin(0), costs.argmin(0))
        cols = np.arange(m)
        return candidates[pick, cols], costs[pick, cols]

    def _update_trust(self, idx, states, valid):
        """Halve the trust region of a model move that made things worse, unforeseen (or lost the beam);
        double it, up to one step, where the measurement did at least half of what the model promised."""
        judged = self.proposed[idx]
        actual = np.where(valid, _cost(states, self.targets[idx]), np.inf)
        before, promised = self.before[idx], _cost(self.predicted[idx], self.targets[idx])
        error = np.where(valid, wmae(states, self.predicted[idx]), np.inf)
        known = self.model_error[idx]
        self.model_error[idx[judged]] = np.where(np.isinf(known), error, np.maximum(known, error))[judged]
        surprised = actual > promised + 0.25 * np.abs(before - promised) + 1e-9  # the model did not see it coming
        worse = judged & (actual > before) & surprised
        good = judged & (before - actual >= 0.5 * (before - promised))
        self.radius[idx[worse]] = np.maximum(self.radius[idx[worse]] * 0.5, MIN_RADIUS)
        self.radius[idx[good & ~worse]] = np.minimum(self.radius[idx[good & ~worse]] * 2.0, 1.0)
        self.proposed[idx] = False

    def observe(self, active, dofs, states, valid) -> None:
        idx = np.flatnonzero(active)
        seen = idx[valid]
        self._update_trust(idx, states, valid)
        previous_dofs = self.dofs[seen].copy()
        previous_mismatch = self.mismatch[seen].copy()
        self.dofs[idx] = dofs
        self.states[idx] = np.where(valid[:, None], states, 0.0)
        self.lost[idx] = ~valid
        self.good_dofs[seen] = dofs[valid]
        if len(seen) == 0:
            return
        model_states, model_valid = self._model_states(dofs[valid])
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
