"""Fitting a :class:`~optics_twin.calibrate.model.CalibrationModel` to measured (DOFs, state) samples.

The fit is robust, regularised non-linear least squares (scipy's trust-region reflective solver,
``least_squares(method="trf")``) with Jacobians from the tracer by autograd:

* residuals per sample are the state errors weighted as in WMAE (0.5 for each centre coordinate, 1
  for each semi-axis) and divided by ``residual_scale`` (mm), then passed through the soft-L1
  transform (:func:`robust`): quadratic below that scale and linear above it, like WMAE itself, so a
  few odd samples do not steer the fit;
* a sample whose beam the data saw but the twin loses costs a constant (it has no gradient);
* a weak Gaussian prior pulls every parameter towards the drawing (``theta = 0``), with each
  parameter's width from :class:`~optics_twin.calibrate.model.PriorWidths`: a number the data does
  not determine stays where it was instead of drifting;
* several seeded starts (the drawing and random draws from the prior) are fitted on a subsample,
  and the best is refined on all training samples: half the iterations with a ten times larger
  residual scale (nearly plain least squares, whose Gauss-Newton steps converge fast from far away),
  then the rest with the robust loss at its own scale.

What the data determines is read off the Gauss-Newton approximation of the posterior covariance
``(J^T J + prior)^-1`` at the solution: a parameter whose posterior width is more than half its
prior width is reported as not determined by the data.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
import torch
from scipy.optimize import least_squares
from tqdm import tqdm

from optics_twin.calibrate.errors import WMAE_WEIGHTS
from optics_twin.calibrate.model import CalibrationModel, jacobian


@dataclass
class FitSettings:
    """Settings of :func:`fit_model` (lengths mm)."""

    residual_scale: float = 0.01  # mm: errors below it are weighed quadratically, above it linearly
    lost_residual: float = 0.5  # mm per component: the cost of a sample the twin loses and the data saw
    prior_weight: float = 1.0  # 1: a one-sigma change from the drawing costs as much as one residual_scale
    restarts: int = 3  # random starts besides the drawing
    restart_spread: float = 1.0  # random starts are drawn from the prior, widened by this factor
    restart_samples: int = 400  # samples the starts are compared on
    restart_iterations: int = 8
    iterations: int = 40  # solver iterations of the final fit
    seed: int = 0


@dataclass
class FitResult:
    theta: np.ndarray
    cost: float
    iterations: int
    starts: list = field(default_factory=list)  # (start, cost on the subsample) per start
    posterior_std: np.ndarray | None = None  # in units of each parameter's prior width
    singular_values: np.ndarray | None = None


def robust(r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The soft-L1 residual transform and its derivative: ``rho(r) = sign(r) sqrt(2 (sqrt(1 + r^2) - 1))``.

    Its square is the soft-L1 loss (quadratic below 1, linear above), so plain least squares on rho(r)
    is robust least squares on r; the prior's residuals are left quadratic.
    """
    root = np.sqrt(1.0 + r * r)
    rho = np.sign(r) * np.sqrt(2.0 * (root - 1.0))
    small = np.abs(r) < 1e-6
    derivative = np.where(small, 1.0, r / (root * np.where(small, 1.0, rho)))
    return np.where(small, r, rho), derivative


class Objective:
    """Residuals and their Jacobian for scipy, sharing one trace per point."""

    def __init__(self, model: CalibrationModel, dofs, states, settings: FitSettings):
        self.model, self.settings = model, settings
        self.dofs = torch.as_tensor(np.asarray(dofs, float))
        self.states = np.asarray(states, float)
        self.n = len(self.states)
        self._cache: tuple[bytes, np.ndarray, np.ndarray] | None = None

    def _residual_parts(self, states: np.ndarray, valid: np.ndarray, theta: np.ndarray):
        weights = WMAE_WEIGHTS / self.settings.residual_scale
        residual, slope = robust((states - self.states) * weights)
        residual[~valid] = robust(np.array(self.settings.lost_residual / self.settings.residual_scale))[0]
        prior = np.sqrt(self.settings.prior_weight)
        return np.concatenate([residual.ravel(), prior * theta]), weights * slope

    def residuals(self, theta):
        """Residuals at ``theta`` from one forward trace (no gradients): what the solver's trial steps need."""
        if self._cache is not None and self._cache[0] == np.asarray(theta, float).tobytes():
            return self._cache[1]
        with torch.no_grad():
            states, valid = self.model.states(torch.as_tensor(theta, dtype=torch.float64), self.dofs)
        return self._residual_parts(states.numpy(), valid.numpy(), theta)[0]

    def jac(self, theta):
        """The Jacobian of the residuals at ``theta`` (and the residuals, cached), by autograd."""
        key = np.asarray(theta, float).tobytes()
        if self._cache is None or self._cache[0] != key:
            s, valid, jac = jacobian(self.model, torch.as_tensor(theta, dtype=torch.float64), self.dofs)
            s, valid, jac = s.numpy(), valid.numpy(), jac.numpy()
            r, scale = self._residual_parts(s, valid, theta)
            jac = jac * scale[:, :, None]
            jac[~valid] = 0.0
            prior = np.sqrt(self.settings.prior_weight)
            j = np.concatenate([jac.reshape(-1, len(theta)), prior * np.eye(len(theta))])
            self._cache = (key, r, j)
        return self._cache[2]


def _solve(objective: Objective, theta0: np.ndarray, iterations: int, progress=None):
    def fun(theta):
        if progress is not None:
            progress.update(1)
        return objective.residuals(theta)

    return least_squares(
        fun,
        theta0,
        jac=objective.jac,
        method="trf",
        x_scale="jac",
        max_nfev=iterations,
        xtol=1e-10,
        ftol=1e-10,
        gtol=1e-10,
    )


def fit_model(model: CalibrationModel, dofs, states, settings: FitSettings, show_progress: bool = True) -> FitResult:
    """Fit ``model`` to samples whose beam the data saw: ``dofs`` (n, D) mm/deg, ``states`` (n, 4) mm."""
    rng = np.random.default_rng(settings.seed)
    n = len(dofs)
    starts = [np.zeros(model.size)] + [
        rng.normal(0.0, settings.restart_spread, model.size) for _ in range(settings.restarts)
    ]
    total = settings.iterations + (len(starts) * settings.restart_iterations if len(starts) > 1 else 0)
    progress = tqdm(total=total, desc=f"calibrating {model.beamline.name}", unit="iter", disable=not show_progress)
    tried = []
    best = starts[0]
    if len(starts) > 1:
        subset = rng.permutation(n)[: min(n, settings.restart_samples)]
        sub = Objective(model, dofs[subset], states[subset], settings)
        for k, theta0 in enumerate(starts):
            result = _solve(sub, theta0, settings.restart_iterations, progress)
            tried.append((k, float(result.cost)))
        best_k = min(tried, key=lambda t: t[1])[0]
        best = _solve(sub, starts[best_k], settings.restart_iterations, None).x
    # first nearly plain least squares (ten times the residual scale: fast Gauss-Newton convergence from
    # far away), then the robust loss at its own scale for the rest of the iterations
    coarse = FitSettings(**{**asdict(settings), "residual_scale": 10.0 * settings.residual_scale})
    result = _solve(Objective(model, dofs, states, coarse), best, settings.iterations // 2, progress)
    objective = Objective(model, dofs, states, settings)
    result = _solve(objective, result.x, settings.iterations - settings.iterations // 2, progress)
    progress.close()
    posterior, singular = identifiability(result.jac, model.size, settings.prior_weight)
    return FitResult(result.x, float(result.cost), int(result.nfev), tried, posterior, singular)


def identifiability(jac: np.ndarray, n_params: int, prior_weight: float):
    """Posterior widths (in units of each parameter's prior width sigma, whatever the prior's weight) and the
    singular values of the data part of the Jacobian."""
    data = jac[:-n_params]
    hessian = data.T @ data + prior_weight * np.eye(n_params)
    covariance = np.linalg.inv(hessian)
    posterior = np.sqrt(np.clip(np.diag(covariance), 0.0, None))  # in units of each prior width sigma
    singular = np.linalg.svd(data, compute_uv=False)
    return posterior, singular


def settings_dict(settings: FitSettings) -> dict:
    return asdict(settings)
