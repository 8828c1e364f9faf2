"""Optional dependencies: a command that needs a missing extra says which, in one line, and exits 2."""

import importlib.util

import pytest

from optics_twin import extras
from tests.conftest import REPO


@pytest.fixture
def without(monkeypatch):
    """Make the named top-level modules look uninstalled to optics_twin.extras."""

    def hide(*modules):
        real = importlib.util.find_spec
        monkeypatch.setattr(
            extras.importlib.util, "find_spec", lambda name, *a: None if name in modules else real(name, *a)
        )

    return hide


def test_require_names_the_extra_and_the_pip_package(without):
    without("sko", "cma")
    with pytest.raises(extras.MissingExtraError, match=r"needs scikit-opt, cma, in the 'baselines' extra"):
        extras.require("baselines", "a command")
    extras.require("bluesky", "a command")  # installed here: no error
    with pytest.raises(KeyError):
        extras.require("nope", "a command")


def test_only_the_baselines_a_command_runs_are_required(without):
    without("bayes_opt")
    extras.require_baselines(["DE", "GA", "NM"], "rl.benchmark")  # sko is there; NM is scipy's
    with pytest.raises(extras.MissingExtraError, match=r"rl.benchmark \(BO\) needs bayesian-optimization"):
        extras.require_baselines(["DE", "BO"], "rl.benchmark")


def test_benchmark_and_bluesky_demo_exit_2_before_any_work(without, capsys):
    from rl.benchmark import main as benchmark
    from rl.bluesky_demo import main as bluesky_demo

    without("sko", "bluesky")
    system1 = str(REPO / "beamlines" / "system1.yaml")
    assert benchmark(["--beamline", system1, "--quick", "--methods", "DE"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "pip install 'optics-twin[baselines]'" in err
    assert bluesky_demo([system1]) == 2
    assert "pip install 'optics-twin[bluesky]'" in capsys.readouterr().err


def test_training_logs_without_tensorboard(without, tmp_path, capsys):
    from rl.run_folder import RunLog

    without("tensorboard")
    log = RunLog(tmp_path)
    log.log(5, "eval", {"coverage": 0.5})
    log.close()
    assert "optics-twin[tensorboard]" in capsys.readouterr().err
    assert (tmp_path / "metrics.csv").read_text().count("\n") == 2 and not (tmp_path / "tensorboard").exists()
