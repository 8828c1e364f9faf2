"""The fitted polynomials the calibrated twin is measured against, checked against independent solutions."""

import numpy as np
import pytest
from scipy.optimize import least_squares

from benchmarks.polynomial_fits import (
    linear_fit,
    quadratic_features,
    quadratic_huber_fit,
    quadratic_ridge_fit,
    ridge_loo,
    robust_fit,
    standardise,
)

LOW, HIGH = np.array([-1.0, -1.0, -0.5]), np.array([1.0, 1.0, 0.5])


def samples(n, seed=0):
    rng = np.random.default_rng(seed)
    dofs = rng.uniform(LOW, HIGH, (n, 3))
    u = standardise(dofs, LOW, HIGH)
    truth = 0.3 + u @ [1.0, -0.5, 0.2] + 0.05 * u[:, 0] ** 2 - 0.03 * u[:, 1] * u[:, 2]
    return dofs, np.column_stack([truth, 2 * truth]), np.ones(n, bool)


def test_standardise_maps_the_ranges_onto_minus_one_to_one():
    assert np.allclose(standardise(np.array([LOW, HIGH, (LOW + HIGH) / 2]), LOW, HIGH), [[-1] * 3, [1] * 3, [0] * 3])


def test_quadratic_fits_recover_an_exact_quadratic_and_the_linear_fit_cannot():
    dofs, states, valid = samples(200)
    test_dofs, test_states, _ = samples(50, seed=1)
    for fit in (quadratic_ridge_fit, quadratic_huber_fit):
        predicted, ok = fit(dofs, states, valid, LOW, HIGH)(test_dofs)
        assert ok.all()
        assert np.abs(predicted - test_states).max() < 1e-4
    linear, _ = linear_fit(dofs, states, valid, LOW, HIGH)(test_dofs)
    assert np.abs(linear - test_states).max() > 0.01


def test_ridge_loo_picks_the_penalty_that_brute_force_leave_one_out_picks():
    rng = np.random.default_rng(3)
    free, penalised = rng.normal(size=(40, 2)), rng.normal(size=(40, 6))
    y = free @ [1.0, -1.0] + penalised @ rng.normal(0, 0.3, 6) + rng.normal(0, 0.5, 40)
    grid = np.logspace(-4, 2, 7)

    def fit(rows, alpha):  # the partially penalised normal equations, solved directly
        x = np.column_stack([penalised[rows], free[rows], np.ones(len(rows))])
        penalty = np.diag([alpha] * 6 + [0.0] * 3)
        return np.linalg.solve(x.T @ x + penalty, x.T @ y[rows])

    def brute(g):
        alpha = ridge_loo(free, penalised, y, np.array([g]))[1]
        errors = []
        for i in range(len(y)):
            c = fit(np.delete(np.arange(len(y)), i), alpha)
            errors.append(abs(np.concatenate([penalised[i], free[i], [1.0]]) @ c - y[i]))
        return np.mean(errors), alpha

    scored = [brute(g) for g in grid]
    coef, alpha = ridge_loo(free, penalised, y, grid)
    assert alpha == pytest.approx(min(scored)[1])
    assert np.allclose(coef, fit(np.arange(len(y)), alpha), atol=1e-10)


def test_ridge_loo_stays_finite_where_the_fit_interpolates():
    rng = np.random.default_rng(4)
    free, penalised = rng.normal(size=(10, 2)), rng.normal(size=(10, 30))  # more features than rows
    y = free @ [1.0, 2.0] + rng.normal(0, 0.1, 10)
    coef, alpha = ridge_loo(free, penalised, y)
    assert np.isfinite(coef).all() and alpha > 0


def test_robust_fit_is_scipys_huber_least_squares():
    rng = np.random.default_rng(5)
    x = rng.normal(size=(300, 4))
    y = x @ [0.1, -0.2, 0.3, 0.05] + 0.01 + rng.normal(0, 0.005, 300)
    y[:30] += rng.choice([-1, 1], 30) * 0.5  # a tenth of the samples far off (a vignetted spot)
    ours = robust_fit(x, y, scale=0.01)
    a = np.column_stack([x, np.ones(300)])
    scipys = least_squares(lambda c: a @ c - y, np.zeros(5), loss="huber", f_scale=0.01, xtol=1e-14, ftol=1e-14).x
    assert np.allclose(ours, scipys, atol=1e-7)
    assert np.abs(ours[:4] - [0.1, -0.2, 0.3, 0.05]).max() < 2e-3  # the outliers barely move it
    plain = np.linalg.lstsq(a, y, rcond=None)[0]
    assert np.abs(plain[:4] - [0.1, -0.2, 0.3, 0.05]).max() > np.abs(ours[:4] - [0.1, -0.2, 0.3, 0.05]).max()


def test_quadratic_features_are_every_product_once():
    u = np.array([[2.0, 3.0]])
    features, pairs = quadratic_features(u)
    assert pairs == [(0, 0), (0, 1), (1, 1)]
    assert features.tolist() == [[2.0, 3.0, 4.0, 6.0, 9.0]]
