"""Fitted polynomials of a beamline's state in its DOFs: the empirical models the physics is measured against.

Each ``*_fit(dofs, states, valid, low, high)`` fits on the rows with a spot and returns a predictor
``dofs -> (states, valid)`` in the form ``optics_twin.calibrate.predict`` returns (every row predicted
valid: a polynomial cannot say where the beam is lost). DOFs in the beamline's units (mm, degrees) are
standardised to [-1, 1] over their ranges (``low``, ``high``); states in mm.

- ``linear_fit``: a least-squares plane per state component.
- ``quadratic_ridge_fit``: every linear and second-order term (1 + D + D (D + 1) / 2 features), ridge
  penalty chosen per component by exact leave-one-out error over a grid (closed form from the SVD).
- ``quadratic_huber_fit``: the same features under a Huber loss at 0.01 mm (outliers such as vignetted
  spots weigh linearly), with the penalty the ridge fit chose (iteratively reweighted least squares).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np

Predictor = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
RIDGE_GRID = np.logspace(-8, 2, 21)  # penalties tried, relative to the mean squared feature


def standardise(dofs: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """DOF offsets (mm, degrees) mapped to [-1, 1] over their ranges."""
    return 2 * (np.asarray(dofs, float) - low) / (high - low) - 1


def quadratic_features(u: np.ndarray) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """``[u, u_i u_j for i <= j]`` of standardised DOFs ``u`` (n, D), and the ``(i, j)`` of each product."""
    pairs = list(itertools.combinations_with_replacement(range(u.shape[1]), 2))
    return np.column_stack([u] + [u[:, i] * u[:, j] for i, j in pairs]), pairs


def robust_fit(
    features: np.ndarray, target: np.ndarray, scale: float = 0.01, ridge: float = 0.0, penalised: int = 0
) -> np.ndarray:
    """Coefficients (intercept last) minimising sum Huber(residual; ``scale`` mm) + ridge / 2 * |c|^2 over
    the first ``penalised`` features, by iteratively reweighted least squares from the least-squares
    solution: each step a weighted ridge solve with Huber's weights min(1, scale / |r|). The loss is
    convex, so this is its minimum (to 1e-12 in the coefficients)."""
    x = np.column_stack([features, np.ones(len(features))])
    penalty = np.diag(np.where(np.arange(x.shape[1]) < penalised, ridge, 0.0))
    c = np.linalg.lstsq(x, target, rcond=None)[0]
    for _ in range(200):
        w = np.minimum(1.0, scale / np.maximum(np.abs(x @ c - target), 1e-15))
        new = np.linalg.solve((x * w[:, None]).T @ x + penalty, (x * w[:, None]).T @ target)
        if np.max(np.abs(new - c)) < 1e-12:
            return new
        c = new
    return c


def ridge_loo(
    free: np.ndarray, penalised: np.ndarray, y: np.ndarray, grid: np.ndarray = RIDGE_GRID
) -> tuple[np.ndarray, float]:
    """Least squares of ``y ~ [penalised, free, 1]`` with a ridge penalty on the ``penalised`` coefficients
    only (so a large one shrinks towards the fit in ``free`` alone), the penalty from ``grid`` (times the
    mean squared penalised feature, times n) that minimises the exact leave-one-out mean absolute error.
    Returns the coefficients in that order (intercept last) and the penalty."""
    n = len(y)
    base = np.column_stack([free, np.ones(n)])
    q_base, _ = np.linalg.qr(base)
    project = lambda a: a - q_base @ (q_base.T @ a)  # noqa: E731  (the part outside the free features' span)
    p_res, y_res = project(penalised), project(y)
    u, s, vt = np.linalg.svd(p_res, full_matrices=False)
    rank = s > s[0] * 1e-10 if len(s) else s > 0  # directions of zero size lie in the free features' span
    u, s, vt = u[:, rank], s[rank], vt[rank]
    uty = u.T @ y_res
    # the leave-one-out residual (y_i - fit_i) / (1 - h_ii), both parts split into what lies outside every
    # feature's span and what the penalty leaves, so that it stays exact where the fit interpolates
    outside = y_res - u @ uty
    leverage_outside = np.maximum(1.0 - (q_base**2).sum(1) - (u**2).sum(1), 0.0)
    scale = float((p_res**2).mean()) or 1.0
    best = None
    for alpha in grid * scale * n:
        kept = alpha / (s**2 + alpha)
        loo = np.abs((outside + u @ (kept * uty)) / np.maximum(leverage_outside + (u**2) @ kept, 1e-300)).mean()
        if best is None or loo < best[0]:
            best = (loo, alpha)
    alpha = best[1]
    c_pen = vt.T @ (s / (s**2 + alpha) * uty)
    c_free = np.linalg.lstsq(base, y - penalised @ c_pen, rcond=None)[0]
    return np.concatenate([c_pen, c_free]), float(alpha)


def _predictor(features: Callable[[np.ndarray], np.ndarray], coef: np.ndarray) -> Predictor:
    def predict(dofs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f = features(dofs)
        return np.column_stack([f, np.ones(len(f))]) @ coef, np.ones(len(f), bool)

    return predict


def linear_fit(dofs, states, valid, low, high) -> Predictor:
    """A least-squares plane per state component, on the rows with a spot."""
    u = standardise(dofs[valid], low, high)
    coef = np.linalg.lstsq(np.column_stack([u, np.ones(len(u))]), states[valid], rcond=None)[0]
    return _predictor(lambda d: standardise(d, low, high), coef)


def _second_order_first(low, high) -> Callable[[np.ndarray], np.ndarray]:
    """Features ``[u_i u_j, u]``: the penalised products first, then the free linear terms."""

    def features(dofs):
        u = standardise(dofs, low, high)
        return np.column_stack([quadratic_features(u)[0][:, u.shape[1] :], u])

    return features


def quadratic_ridge_fit(dofs, states, valid, low, high) -> Predictor:
    """Every term up to second order; the products' ridge penalty per component by leave-one-out error."""
    features, d = _second_order_first(low, high), dofs.shape[1]
    x, y = features(dofs[valid]), states[valid]
    coef = np.column_stack([ridge_loo(x[:, -d:], x[:, :-d], y[:, c])[0] for c in range(y.shape[1])])
    return _predictor(features, coef)


def quadratic_huber_fit(dofs, states, valid, low, high, scale: float = 0.01) -> Predictor:
    """Every term up to second order under a Huber loss at ``scale`` mm, the products' penalty the ridge
    fit's."""
    features, d = _second_order_first(low, high), dofs.shape[1]
    x, y = features(dofs[valid]), states[valid]
    coef = []
    for c in range(y.shape[1]):
        alpha = ridge_loo(x[:, -d:], x[:, :-d], y[:, c])[1]
        coef.append(robust_fit(x, y[:, c], scale, alpha, penalised=x.shape[1] - d))
    return _predictor(features, np.column_stack(coef))
