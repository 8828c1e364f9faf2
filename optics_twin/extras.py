"""Optional dependencies: which extra holds what, and a one-line error when a command needs a missing one.

The core install is the twin (tracing, calibration, the environment, the agents, the viewers). The
baselines and the facility stack are extras, so that tracing a YAML file does not install BoTorch twice:

- ``baselines``: scikit-opt (DE, GA, PSO), bayesian-optimization (BO), cma (CMA-ES), xopt (TuRBO);
- ``bluesky``: bluesky, ophyd and blop (the RunEngine, devices and NSLS-II's optimisation agent);
- ``tensorboard``: TensorBoard event files next to a training run's ``metrics.csv``;
- ``scale``: Ray (Tune), for ``rl.sweep``'s trials on every core or a cluster (without it they run serially).

``pip install -e ".[test]"`` installs them all.
"""

from __future__ import annotations

import importlib.util

from optics_twin.errors import UsageError

EXTRAS: dict[str, tuple[str, ...]] = {
    "baselines": ("sko", "bayes_opt", "cma", "xopt"),
    "bluesky": ("bluesky", "ophyd", "blop"),
    "tensorboard": ("tensorboard",),
    "scale": ("ray",),
}

DISTRIBUTIONS = {"sko": "scikit-opt", "bayes_opt": "bayesian-optimization"}
"""The pip name of a module where it differs from the module's."""

BASELINE_MODULES = {"DE": "sko", "GA": "sko", "PSO": "sko", "BO": "bayes_opt", "CMA-ES": "cma", "TuRBO": "xopt"}
"""The module each baseline method imports (NM is scipy's, in the core)."""


class MissingExtraError(UsageError):
    """A command needs an optional dependency that is not installed; the message names the extra."""


def installed(module: str) -> bool:
    """Whether a top-level ``module`` can be imported, found without importing it."""
    return importlib.util.find_spec(module) is not None


def require(extra: str, needed_by: str, modules: tuple[str, ...] | None = None) -> None:
    """Raise :class:`MissingExtraError` unless every module of ``extra`` (or ``modules`` of it) is installed.

    ``needed_by`` says who needs it, e.g. ``"rl.benchmark's DE"``; the message ends with the pip command.
    """
    if extra not in EXTRAS:
        raise KeyError(f"no extra {extra!r}; extras are {sorted(EXTRAS)}")
    missing = [m for m in (modules or EXTRAS[extra]) if not installed(m)]
    if missing:
        raise MissingExtraError(
            f"{needed_by} needs {', '.join(DISTRIBUTIONS.get(m, m) for m in missing)}, in the '{extra}' extra: "
            f"pip install 'optics-twin[{extra}]'"
        )


def require_baselines(methods, needed_by: str) -> None:
    """Check, before any work, that every baseline in ``methods`` can be imported."""
    modules = tuple(dict.fromkeys(BASELINE_MODULES[m] for m in methods if m in BASELINE_MODULES))
    if modules:
        missing = [m for m in methods if m in BASELINE_MODULES and not installed(BASELINE_MODULES[m])]
        require("baselines", f"{needed_by} ({', '.join(missing) or 'baselines'})", modules)
