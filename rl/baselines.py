"""Black-box optimisers as alignment baselines: the paper's DE, GA, PSO (scikit-opt) and Bayesian
optimisation, and what practitioners reach for today: Nelder-Mead, CMA-ES and trust-region BO.

Each minimises WMAE(state(dofs), target) over the adjustable DOFs inside their ranges, one optimiser
per (initial configuration, target) pair, starting from the pair's initial configuration. All pairs
advance together one *iteration* at a time, as the paper counts them: one generation of the
population for DE, GA and PSO, one query for BO. The candidates of all pairs in an iteration are
measured as one batched trace; scikit-opt's own operators (mutation, crossover, selection, velocity
and position updates) do the searching, and the global numpy RNG they use is seeded once, so runs are
reproducible.

What each iteration costs in beam measurements (state evaluations), besides the one measurement of
the initial configuration that every method (and the agent) starts from:

* DE (population P, default 50): P per generation (the trial vectors), plus P for the initial
  population in the first. scikit-opt's own ``DE.run`` re-measures the current population in every
  selection (2P per generation); its values are already known, so we reuse them.
* GA (P = 50): P per generation. Its binary chromosomes start at random in the DOF box
  (scikit-opt has no encoder from a real-valued start).
* PSO (P = 40): P per iteration. The initial configuration seeds particle 0's personal best;
  scikit-opt's measurement of the random initial swarm is never used by its algorithm, so it is skipped.
* BO (bayesian-optimization, UCB kappa 2.576): 1 per query. The initial configuration is registered
  first. The acquisition is maximised over 1000 random points and 1 L-BFGS-B start (the package's
  default is 10000 and 10, about 10x slower).

* NM (scipy's Nelder-Mead): 1 to D + 2 per iteration as the simplex moves (counted exactly).
* CMA-ES (``cma``, population 4 + 3 ln D): one generation per iteration.
* TuRBO (Xopt's expected-improvement generator with its trust-region controller): 1 per query.

NM, CMA-ES and TuRBO start from the initial configuration with a local search region (a simplex, a
step size, a trust region and travel limit), as an operator would run them, not from a random
global design. A lost beam scores the environment's penalty as its WMAE (the sensor's width +
height, mm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rl.env import AlignmentTask, wmae

METHODS = ("DE", "GA", "PSO", "BO", "NM", "CMA-ES", "TuRBO")
PAPER_METHODS = ("DE", "GA", "PSO", "BO")


@dataclass
class BaselineSettings:
    de_population: int = 50
    de_f: float = 0.5
    de_crossover: float = 0.3
    ga_population: int = 50
    ga_mutation: float = 0.001
    pso_population: int = 40
    bo_kappa: float = 2.576
    bo_random_points: int = 1000
    bo_lbfgs_starts: int = 1
    nm_simplex: float = 0.25  # initial simplex edge, in half-ranges of each DOF
    cma_sigma: float = 0.25  # initial step size, in half-ranges
    cma_population: int | None = None  # default 4 + 3 ln(D)
    turbo_length: float = 0.25  # initial trust-region edge, in full ranges
    turbo_travel: float = 0.25  # largest move per query, in full ranges (a beamline's travel limit)


@dataclass
class SearchTrace:
    """Best-so-far WMAE per pair after each iteration, and the measurements it took."""

    method: str
    best_wmae: np.ndarray  # (n, K + 1) mm; column 0 is the initial configuration
    measurements: np.ndarray  # (K + 1,) cumulative beam measurements per pair at the end of iteration k


class Measurements:
    """Scores candidate DOF vectors of many pairs with one batched backend call."""

    def __init__(self, task: AlignmentTask, targets: np.ndarray):
        self.task, self.targets = task, targets
        self.penalty = -task.lost_penalty

    def single(self, pair: int, dofs: np.ndarray) -> float:
        """WMAE of one candidate (D,) of one pair: one beam measurement."""
        states, valid = self.task.measure(np.asarray(dofs, float)[None])
        return float(np.where(valid, wmae(states, self.targets[pair][None], self.task.beta), self.penalty)[0])

    def __call__(self, candidates: list[np.ndarray]) -> list[np.ndarray]:
        sizes = [len(c) for c in candidates]
        states, valid = self.task.measure(np.concatenate(candidates))
        owners = np.repeat(np.arange(len(candidates)), sizes)
        scores = np.where(valid, wmae(states, self.targets[owners], self.task.beta), self.penalty)
        return np.split(scores, np.cumsum(sizes)[:-1])


def _import_sko():
    """Import scikit-opt without its import-time ``multiprocessing.set_start_method('fork')``, which fails
    once a start method is set and would otherwise change it for the whole process."""
    import multiprocessing

    original = multiprocessing.set_start_method
    multiprocessing.set_start_method = lambda *args, **kwargs: None
    try:
        import sko.DE
        import sko.GA
        import sko.PSO
    finally:
        multiprocessing.set_start_method = original
    return sko


def _initial_scores(task, dofs0, targets) -> np.ndarray:
    return np.concatenate(Measurements(task, targets)([d[None] for d in dofs0]))


def _no_measurement(x):
    """Stands in for scikit-opt's objective where its value is never used (PSO's initial swarm)."""
    return np.zeros(len(np.atleast_2d(x)))


def run_de(
    task: AlignmentTask, dofs0, targets, iterations: int, settings: BaselineSettings, seed: int = 0
) -> SearchTrace:
    del seed  # scikit-opt draws from numpy's global RNG, seeded by run_method
    DE = _import_sko().DE.DE

    measure = Measurements(task, targets)
    low, high = task.low, task.high
    pop = settings.de_population
    optimisers = []
    for x0 in dofs0:
        de = DE(
            func=_no_measurement,
            n_dim=len(low),
            F=settings.de_f,
            size_pop=pop,
            max_iter=iterations,
            prob_mut=settings.de_crossover,
            lb=low,
            ub=high,
        )
        de.X[0] = x0
        optimisers.append(de)
    best = np.empty((len(dofs0), iterations + 1))
    best[:, 0] = _initial_scores(task, dofs0, targets)
    values = measure([de.X for de in optimisers])
    for k in range(1, iterations + 1):
        for de in optimisers:
            de.mutation()
            de.crossover()
        trial_values = measure([de.U for de in optimisers])
        for i, de in enumerate(optimisers):  # scikit-opt's greedy selection, with known values reused
            keep = values[i] < trial_values[i]
            de.X = np.where(keep[:, None], de.X, de.U)
            values[i] = np.where(keep, values[i], trial_values[i])
            best[i, k] = min(best[i, k - 1], values[i].min())
    measurements = 1 + pop + pop * np.arange(iterations + 1)
    measurements[0] = 1
    return SearchTrace("DE", best, measurements)


def run_ga(
    task: AlignmentTask, dofs0, targets, iterations: int, settings: BaselineSettings, seed: int = 0
) -> SearchTrace:
    del seed  # scikit-opt draws from numpy's global RNG, seeded by run_method
    GA = _import_sko().GA.GA

    measure = Measurements(task, targets)
    low, high = task.low, task.high
    pop = settings.ga_population
    optimisers = [
        GA(
            func=_no_measurement,
            n_dim=len(low),
            size_pop=pop,
            max_iter=iterations,
            prob_mut=settings.ga_mutation,
            lb=low,
            ub=high,
            precision=1e-6,
        )
        for _ in dofs0
    ]
    best = np.empty((len(dofs0), iterations + 1))
    best[:, 0] = _initial_scores(task, dofs0, targets)
    for k in range(1, iterations + 1):
        for ga in optimisers:
            ga.X = ga.chrom2x(ga.Chrom)
        values = measure([ga.X for ga in optimisers])
        for i, ga in enumerate(optimisers):  # one scikit-opt generation, with the measured values
            ga.Y_raw = ga.Y = values[i]
            ga.ranking()
            ga.selection()
            ga.crossover()
            ga.mutation()
            best[i, k] = min(best[i, k - 1], values[i].min())
    return SearchTrace("GA", best, 1 + pop * np.arange(iterations + 1))


def run_pso(
    task: AlignmentTask, dofs0, targets, iterations: int, settings: BaselineSettings, seed: int = 0
) -> SearchTrace:
    del seed  # scikit-opt draws from numpy's global RNG, seeded by run_method
    PSO = _import_sko().PSO.PSO

    measure = Measurements(task, targets)
    low, high = task.low, task.high
    pop = settings.pso_population
    best = np.empty((len(dofs0), iterations + 1))
    best[:, 0] = _initial_scores(task, dofs0, targets)
    optimisers = []
    for i, x0 in enumerate(dofs0):
        pso = PSO(func=_no_measurement, n_dim=len(low), pop=pop, max_iter=iterations, lb=low, ub=high)
        pso.pbest_x[0], pso.pbest_y[0] = x0, best[i, 0]
        pso.gbest_x, pso.gbest_y = x0[None].copy(), best[i, 0]
        optimisers.append(pso)
    for k in range(1, iterations + 1):
        for pso in optimisers:
            pso.update_V()
            pso.update_X()
        values = measure([pso.X for pso in optimisers])
        for i, pso in enumerate(optimisers):
            pso.Y = values[i].reshape(-1, 1)
            pso.update_pbest()
            pso.update_gbest()
            best[i, k] = min(best[i, k - 1], values[i].min())
    return SearchTrace("PSO", best, 1 + pop * np.arange(iterations + 1))


def run_bo(
    task: AlignmentTask, dofs0, targets, iterations: int, settings: BaselineSettings, seed: int = 0
) -> SearchTrace:
    from bayes_opt import BayesianOptimization, acquisition

    class UCB(acquisition.UpperConfidenceBound):
        def suggest(self, gp, target_space, n_random=None, n_smart=None, fit_gp=True, random_state=None):
            return super().suggest(
                gp,
                target_space,
                n_random=settings.bo_random_points,
                n_smart=settings.bo_lbfgs_starts,
                fit_gp=fit_gp,
                random_state=random_state,
            )

    measure = Measurements(task, targets)
    names = [f"d{j:02d}" for j in range(len(task.low))]
    bounds = {n: (lo, hi) for n, lo, hi in zip(names, task.low, task.high, strict=True)}
    best = np.empty((len(dofs0), iterations + 1))
    best[:, 0] = _initial_scores(task, dofs0, targets)
    optimisers = []
    for i, x0 in enumerate(dofs0):
        bo = BayesianOptimization(
            f=None,
            pbounds=bounds,
            random_state=seed * 100003 + i,
            verbose=0,
            acquisition_function=UCB(kappa=settings.bo_kappa),
            allow_duplicate_points=True,
        )
        bo.register(params=dict(zip(names, x0, strict=True)), target=-best[i, 0])
        optimisers.append(bo)
    for k in range(1, iterations + 1):
        suggestions = [bo.suggest() for bo in optimisers]
        points = [np.array([[s[n] for n in names]]) for s in suggestions]
        values = measure(points)
        for i, bo in enumerate(optimisers):
            bo.register(params=suggestions[i], target=-float(values[i][0]))
            best[i, k] = min(best[i, k - 1], float(values[i][0]))
    return SearchTrace("BO", best, 1 + np.arange(iterations + 1))


def _scaled(task: AlignmentTask):
    """DOFs scaled to [-1, 1] over their ranges, and back: what NM, CMA-ES and TuRBO search in."""
    centre, half = 0.5 * (task.high + task.low), 0.5 * (task.high - task.low)
    return (lambda q: (q - centre) / half), (lambda u: centre + half * np.clip(u, -1.0, 1.0))


def run_nm(task: AlignmentTask, dofs0, targets, iterations: int, settings: BaselineSettings, seed: int = 0):
    """Nelder-Mead (scipy), one per pair, from the initial configuration with a simplex of
    ``nm_simplex`` half-ranges. An iteration is one scipy iteration (a reflection, and an expansion,
    contraction or shrink as it decides: 1 to D + 2 measurements), counted exactly per pair."""
    from scipy.optimize import minimize

    to_unit, from_unit = _scaled(task)
    measure = Measurements(task, targets)
    n, d = dofs0.shape
    best = np.empty((n, iterations + 1))
    counts = np.zeros((n, iterations + 1))
    best[:, 0], counts[:, 0] = _initial_scores(task, dofs0, targets), 1
    for i in range(n):
        state = {"evaluations": 0, "best": best[i, 0], "k": 0}

        def f(u, i=i, state=state):
            state["evaluations"] += 1
            value = float(measure.single(i, from_unit(u)))
            state["best"] = min(state["best"], value)
            return value

        def after_iteration(_, state=state, i=i):
            state["k"] += 1
            if state["k"] <= iterations:
                best[i, state["k"]], counts[i, state["k"]] = state["best"], 1 + state["evaluations"]

        u0 = to_unit(dofs0[i])
        simplex = np.vstack([u0, u0 + settings.nm_simplex * np.eye(d)])
        minimize(
            f,
            u0,
            method="Nelder-Mead",
            callback=after_iteration,
            bounds=[(-1.0, 1.0)] * d,
            options={"maxiter": iterations, "initial_simplex": simplex, "xatol": 1e-9, "fatol": 1e-12},
        )
        for k in range(state["k"] + 1, iterations + 1):  # it stopped early: nothing more was measured
            best[i, k], counts[i, k] = best[i, k - 1], counts[i, k - 1]
    return SearchTrace("NM", best, counts.mean(axis=0))


def run_cma(task: AlignmentTask, dofs0, targets, iterations: int, settings: BaselineSettings, seed: int = 0):
    """CMA-ES (the ``cma`` package), one per pair, from the initial configuration with step
    ``cma_sigma`` half-ranges; an iteration is one generation, all pairs measured as one batch."""
    import cma

    to_unit, from_unit = _scaled(task)
    measure = Measurements(task, targets)
    n, d = dofs0.shape
    options = {"bounds": [[-1.0] * d, [1.0] * d], "verbose": -9, "seed": seed + 1}
    if settings.cma_population:
        options["popsize"] = settings.cma_population
    strategies = [
        cma.CMAEvolutionStrategy(to_unit(x0), settings.cma_sigma, {**options, "seed": seed * 1000 + i + 1})
        for i, x0 in enumerate(dofs0)
    ]
    best = np.empty((n, iterations + 1))
    best[:, 0] = _initial_scores(task, dofs0, targets)
    population = strategies[0].popsize
    for k in range(1, iterations + 1):
        asked = [np.array(es.ask()) for es in strategies]
        values = measure([from_unit(u) for u in asked])
        for i, es in enumerate(strategies):
            es.tell(list(asked[i]), list(values[i]))
            best[i, k] = min(best[i, k - 1], values[i].min())
    return SearchTrace("CMA-ES", best, 1 + population * np.arange(iterations + 1))


def run_turbo(task: AlignmentTask, dofs0, targets, iterations: int, settings: BaselineSettings, seed: int = 0):
    """Trust-region Bayesian optimisation as facilities run it: Xopt's expected-improvement generator
    with its TuRBO controller (BoTorch underneath), started from the initial configuration, one query
    (one measurement) per iteration, each move limited to ``turbo_travel`` of the ranges."""

    import torch

    default_dtype = torch.get_default_dtype()
    try:  # importing Xopt's generators sets torch's default dtype to float64 for the whole process
        from xopt import VOCS
        from xopt.generators.bayesian import ExpectedImprovementGenerator
    finally:
        torch.set_default_dtype(default_dtype)
    torch.set_default_dtype(torch.float64)  # what its models expect while they run; restored below
    try:
        return _run_turbo(task, dofs0, targets, iterations, settings, seed, VOCS, ExpectedImprovementGenerator)
    finally:
        torch.set_default_dtype(default_dtype)


def _run_turbo(task, dofs0, targets, iterations, settings, seed, VOCS, ExpectedImprovementGenerator):
    import warnings

    import pandas as pd
    import torch

    measure = Measurements(task, targets)
    n, d = dofs0.shape
    names = [f"d{j:02d}" for j in range(d)]
    vocs = VOCS(
        variables={name: [float(lo), float(hi)] for name, lo, hi in zip(names, task.low, task.high, strict=True)},
        objectives={"wmae": "MINIMIZE"},
    )
    best = np.empty((n, iterations + 1))
    best[:, 0] = _initial_scores(task, dofs0, targets)
    for i in range(n):
        torch.manual_seed(seed * 100003 + i)
        generator = ExpectedImprovementGenerator(
            vocs=vocs, turbo_controller="optimize", max_travel_distances=[settings.turbo_travel] * d
        )
        generator.turbo_controller.length = settings.turbo_length
        generator.numerical_optimizer.n_restarts = 2
        generator.add_data(pd.DataFrame([{**dict(zip(names, dofs0[i], strict=True)), "wmae": best[i, 0]}]))
        rng = np.random.default_rng(seed * 100003 + i)
        best_x = dofs0[i].copy()
        for k in range(1, iterations + 1):
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    candidate = generator.generate(1)[0]
                x = np.array([candidate[name] for name in names])
            except ValueError:
                # Xopt's trust region, its travel box and the ranges can fail to intersect when the best
                # point sits on a range's edge (BoTorch: "Lower bounds cannot exceed upper bounds"): query
                # a random point within the travel limit of the best one instead, and go on
                span = settings.turbo_travel * (task.high - task.low)
                x = np.clip(best_x + rng.uniform(-span, span), task.low, task.high)
                candidate = dict(zip(names, x, strict=True))
            value = float(measure.single(i, x))
            generator.add_data(pd.DataFrame([{**{name: float(candidate[name]) for name in names}, "wmae": value}]))
            if value < best[i, k - 1]:
                best_x = x
            best[i, k] = min(best[i, k - 1], value)
    return SearchTrace("TuRBO", best, 1 + np.arange(iterations + 1))


RUNNERS = {
    "DE": run_de,
    "GA": run_ga,
    "PSO": run_pso,
    "BO": run_bo,
    "NM": run_nm,
    "CMA-ES": run_cma,
    "TuRBO": run_turbo,
}


def run_method(
    method: str,
    task: AlignmentTask,
    dofs0,
    targets,
    iterations: int,
    seed: int,
    settings: BaselineSettings | None = None,
) -> SearchTrace:
    """Run one baseline on every pair; seeds numpy's global RNG (scikit-opt's) with ``seed``."""
    settings = settings or BaselineSettings()
    np.random.seed(seed)  # noqa: NPY002  (scikit-opt draws from the global legacy RNG)
    return RUNNERS[method](task, dofs0, targets, iterations, settings, seed)


def coverage_and_avg_k(best_wmae: np.ndarray, epsilon: float, max_k: int) -> tuple[float, float, np.ndarray]:
    """The paper's metrics from best-so-far curves: coverage, avg(k), and each pair's first k (or max_k)."""
    reached = best_wmae[:, : max_k + 1] <= epsilon
    hit = reached.any(axis=1)
    first = np.where(hit, reached.argmax(axis=1), max_k)
    return float(hit.mean()), float(first.mean()), first
