"""A sensor guard: any aligner's moves vetted by a model before the machine makes them.

A policy trained on a twin learns where that twin's camera stops seeing the beam, and a real camera
may stop sooner: the twin reads a spot on the sensor's edge (clipped moments) where a machine whose
camera needs the spot's centre on the sensor reports the beam lost. :class:`SensorGuard` wraps an
aligner and, before each move, predicts the next spot centre with a model (a beamline file: the
calibrated twin, usually the one the agent trained on) corrected by what was just measured,

    predicted = m(q') + (s_measured(q) - m(q))

(``m(q)`` read as the camera reads it, clipped at its edge, so that a spot the camera cuts does not
skew the correction), and halves the move (up to ``halvings`` times, then holds still) while that
centre lies outside the sensor shrunk by ``margin`` mm, or further out than the target itself where
the target is nearer the edge than that (a spot beyond that already may move, but not further out). The
machine never sees a vetoed move; ``vetoed`` counts them.

A deterministic policy held still proposes the same move from the same reading at the next step, and is
held still again: with a target within a few hundredths of a mm of the edge, an agent whose approach
overshoots it stays where it stopped for the rest of the episode. With ``fallback`` (an aligner, usually
:class:`~rl.aligners.ModelAligner` on the same model, which plans to the target itself and shortens its
moves at the edge) such a row takes the fallback's move instead, vetted alike; ``fallback_moves`` counts
them, so that a figure can say how much of an alignment was not the policy's.

Positions are mm and degrees (the DOFs'), spot states mm.
"""

from __future__ import annotations

import numpy as np

from optics_twin.beamline import Beamline
from optics_twin.camera_view import CameraView
from optics_twin.errors import UsageError
from rl.env import AlignmentTask

DEFAULT_MARGIN = 0.02  # mm inside the sensor's edge: a few times the calibrated twin's centre error


class SensorGuard:
    """Wraps ``inner`` (an :class:`~rl.aligners.Aligner`); see the module docstring.

    Args:
        inner: the aligner whose moves are vetted.
        model: the beamline whose predictions vet them (its sensor's size is the limit).
        margin: mm kept between the predicted spot centre and the sensor's edge.
        halvings: how many times a move is halved before the guard holds still instead.
        fallback: an aligner whose move replaces one the guard would hold still (None: hold still).
    """

    def __init__(self, inner, model: Beamline, margin: float = DEFAULT_MARGIN, halvings: int = 3, fallback=None):
        if not np.isfinite(margin) or margin < 0:
            raise ValueError(f"margin must be a finite number of mm >= 0, got {margin!r}")
        if isinstance(halvings, bool) or not isinstance(halvings, int) or halvings < 0:
            raise ValueError(f"halvings must be an integer >= 0, got {halvings!r}")
        self.inner, self.margin, self.halvings = inner, float(margin), halvings
        self.fallback = fallback
        self.name = f"{inner.name} + sensor guard" + (f" (falling back on {fallback.name})" if fallback else "")
        # predictions exist beyond the edge the guard keeps off; the camera's reading gives the correction
        self.view = CameraView.unbounded(model)
        self.half = np.array([model.detector.width, model.detector.height]) / 2
        self.vetoed = 0

    @property
    def last_attention(self):
        return getattr(self.inner, "last_attention", None)

    def _centres(self, dofs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        states, valid = self.view.beyond(np.asarray(dofs, float))
        return np.asarray(states)[:, :2], np.asarray(valid, bool)

    def _as_measured(self, dofs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The model's centres at ``dofs`` (mm) as the camera reads them, and unbounded, from one trace.
        A spot cut by the sensor's edge reads with clipped moments (its unbounded centre lies beyond the
        edge, and a correction from it would pull every prediction back inside); where the camera sees
        nothing, the first are the unbounded centres too."""
        reading = self.view.read(np.asarray(dofs, float))
        return reading.past_the_edge()[0][:, :2], reading.wide[:, :2]

    def reset(self, task: AlignmentTask, dofs, states, targets) -> None:
        self.inner.reset(task, dofs.copy(), states.copy(), targets.copy())
        self.task, self.dofs, self.states = task, np.array(dofs, float), np.array(states, float)
        # the limit per axis: the sensor less the margin, but never short of a target nearer the edge
        self.limit = np.minimum(np.maximum(self.half - self.margin, np.abs(targets[:, :2])), self.half)
        self.vetoed = self.fallback_moves = 0
        if self.fallback is not None:
            self.fallback.reset(task, dofs.copy(), states.copy(), targets.copy())

    def propose(self, active: np.ndarray) -> np.ndarray:
        actions = np.array(self.inner.propose(active), float)
        rows = np.flatnonzero(active)
        if not len(rows):
            return actions
        measured, unbounded = self._as_measured(self.dofs[rows])
        offset = self.states[rows, :2] - measured
        allowed = np.maximum(self.limit[rows], np.abs(unbounded + offset))
        fraction = self._safe_fraction(rows, actions, offset, allowed)
        self.vetoed += int((fraction < 1).sum())
        actions[rows] *= fraction[:, None]
        held = fraction == 0
        if self.fallback is not None and held.any():
            mask = np.zeros_like(active)
            mask[rows[held]] = True
            instead = np.array(self.fallback.propose(mask), float)
            kept = self._safe_fraction(rows[held], instead, offset[held], allowed[held])
            actions[rows[held]] = instead[rows[held]] * kept[:, None]
            self.fallback_moves += int(np.abs(actions[rows[held]]).sum(1).astype(bool).sum())
        return actions

    def _safe_fraction(self, rows: np.ndarray, actions: np.ndarray, offset, allowed) -> np.ndarray:
        """Per row, the fraction of its action (1, 1/2, ... 1/2**halvings, else 0) whose predicted spot
        centre (the model's, plus ``offset`` from the last measurement) stays within ``allowed`` (mm): the
        limit, or on an axis where the spot is beyond it already, no further out than it is."""
        fraction = np.ones(len(rows))
        pending = np.arange(len(rows))  # rows whose current fraction is not yet known to be safe
        for attempt in range(self.halvings + 2):
            if not len(pending):
                break
            if attempt == self.halvings + 1:  # halved as often as allowed and still unsafe: hold still
                fraction[pending] = 0.0
                break
            r = rows[pending]
            moved, _ = self.task.move(self.dofs[r], fraction[pending, None] * actions[r])
            centres, valid = self._centres(moved)
            safe = valid & (np.abs(centres + offset[pending]) <= allowed[pending]).all(1)
            pending = pending[~safe]
            fraction[pending] /= 2.0
        return fraction

    def observe(self, active, dofs, states, valid) -> None:
        self.inner.observe(active, dofs, states, valid)
        if self.fallback is not None:
            self.fallback.observe(active, dofs, states, valid)
        self.dofs[active], self.states[active] = dofs, states


def check_guard_options(guard, fallback: bool) -> None:
    """The CLIs' rule for ``--guard`` and ``--guard-fallback``: a fallback needs a guard (BeamlineError)."""
    if fallback and not guard:
        raise UsageError("--guard-fallback needs --guard (the fallback moves on the guard's model)")


def guarded(inner, model: Beamline, margin: float = DEFAULT_MARGIN, fallback: bool = False) -> SensorGuard:
    """``inner`` behind a sensor guard with ``model`` (a beamline); with ``fallback``, a row the guard would
    hold still takes the model-based aligner's move on the same model (margin in mm)."""
    from rl.aligners.model_based import ModelAligner

    return SensorGuard(inner, model, margin=margin, fallback=ModelAligner(model) if fallback else None)
