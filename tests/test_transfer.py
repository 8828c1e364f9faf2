"""The sim-to-real protocol: a split that cannot leak, its metrics, the machine's camera, the matrix."""

import importlib.util

import numpy as np
import pytest
import yaml

from optics_twin.backends import SurrogateBackend
from optics_twin.beamline import load
from optics_twin.errors import UsageError
from optics_twin.reference import read_dataset
from rl.transfer import REFERENCE, Paths, cell_metrics, judges_report, main, split_indices, subset
from tests.conftest import REPO, committed


def test_the_split_is_reproducible_disjoint_and_complete():
    a_cal, a_machine = split_indices(3000, 300)
    b_cal, b_machine = split_indices(3000, 300)
    assert np.array_equal(a_cal, b_cal) and np.array_equal(a_machine, b_machine)
    assert len(a_cal) == 300 and not set(a_cal) & set(a_machine)
    assert np.array_equal(np.sort(np.r_[a_cal, a_machine]), np.arange(3000))
    other, _ = split_indices(3000, 300, seed=1)
    assert not np.array_equal(other, a_cal)
    with pytest.raises(UsageError, match="calibration-samples"):
        split_indices(100, 100)


def test_first_hit_held_and_the_step_budget_are_counted_as_defined():
    history = np.array(
        [
            [0.5, 0.04, 0.2, 0.2, 0.2],  # hits at k = 1, does not hold
            [0.5, 0.3, 0.04, 0.03, 0.02],  # hits at k = 2 and holds 3 readings
            [0.5, 0.5, 0.5, 0.5, 0.5],  # never
        ]
    )
    # the metric functions read k up to the history's length: pad to the 10-step budget with the last value
    padded = np.concatenate([history, np.repeat(history[:, -1:], 6, axis=1)], axis=1)
    out = cell_metrics(padded, np.array([False, False, True]))
    assert out["coverage_eps0.05_k10"] == pytest.approx(2 / 3)
    assert out["avg_k_eps0.05_k10"] == pytest.approx((1 + 2 + 10) / 3)
    assert out["held_eps0.05_k10"] == pytest.approx(1 / 3)
    assert out["beam_lost"] == pytest.approx(1 / 3)
    assert "coverage_eps0.05_k50" not in out  # 10-step episodes say nothing of a 50-step budget


def test_beam_loss_counts_only_what_an_operator_stopping_at_the_first_hit_would_see():
    inf = np.inf
    history = np.array(
        [
            [0.5, 0.04, 0.2, inf, inf],  # hits at k = 1, loses the beam after: the operator had stopped
            [0.5, 0.3, inf, inf, inf],  # loses it at k = 2, before any hit
            [0.5, 0.5, 0.5, 0.5, 0.5],  # never hits, keeps the beam: all 4 steps taken
            [0.03, inf, inf, inf, inf],  # within epsilon at the start: no step taken, loss unseen
        ]
    )
    out = cell_metrics(history, np.array([True, True, False, True]))
    assert out["beam_lost"] == pytest.approx(3 / 4)
    assert out["lost_before_eps0.05_k4"] == pytest.approx(1 / 4)
    assert out["lost_per_step_eps0.05_k4"] == pytest.approx(1 / (1 + 2 + 4 + 0))
    # the last episode starting off target: its loss at k = 1 comes before any hit and counts
    history[3, 0] = 0.5
    out = cell_metrics(history, np.array([True, True, False, True]))
    assert out["lost_before_eps0.05_k4"] == pytest.approx(2 / 4)
    assert out["lost_per_step_eps0.05_k4"] == pytest.approx(2 / (1 + 2 + 4 + 1))


def test_the_machine_camera_sees_no_spot_off_its_sensor():
    beamline = committed("system1")
    plain = SurrogateBackend(beamline, REPO / "checkpoints" / "surrogates" / "system1_machine.pt")
    camera = SurrogateBackend(beamline, REPO / "checkpoints" / "surrogates" / "system1_machine.pt", sensor_limits=True)
    low, high = beamline.dof_bounds
    dofs = np.random.default_rng(0).uniform(low, high, size=(400, len(low)))
    state, valid = plain.state(dofs)
    seen, seen_valid = camera.state(dofs)
    half = np.array([beamline.detector.width, beamline.detector.height]) / 2
    off = valid & (np.abs(state[:, :2]) > half).any(1)
    assert off.sum() > 50  # the MLP does extrapolate spots off the 4 mm sensor
    assert not seen_valid[off].any() and (seen[off] == 0).all()
    assert np.array_equal(seen_valid, valid & ~off)


@pytest.mark.slow
def test_the_matrix_runs_on_quick_settings_and_writes_its_table(tmp_path, monkeypatch):
    monkeypatch.chdir(REPO)
    out = tmp_path / "matrix"
    agent = "checkpoints/agents/system1_paper_recipe_attention.pt"
    args = ["matrix", "--quick", "--max-k", "3", "--agents", f"nominal={agent}"]
    args += ["--models", "model=beamlines/system1_calibrated_300.yaml"]
    args += ["--guard", "beamlines/system1_calibrated_300.yaml", "--guard-fallback"]
    assert main([*args, "--out", str(out)]) == 0
    if importlib.util.find_spec("ray"):  # the same cells as Ray tasks on two workers: the same table
        assert main([*args, "--workers", "2", "--out", str(tmp_path / "ray")]) == 0
        assert (tmp_path / "ray" / "matrix.csv").read_text() == (out / "matrix.csv").read_text()
    table = (out / "matrix.md").read_text()
    for name in (
        "nominal twin",
        "calibrated twin",
        "machine stand-in",
        "| nominal |",
        "| nominal + guard + model fallback |",
        "| model |",
    ):
        assert name in table
    rows = (out / "matrix.csv").read_text().splitlines()
    assert len(rows) == 1 + 3 * 3  # header, three rows (agent, the agent guarded, model) x three environments
    assert (out / "matrix.png").stat().st_size > 10_000


def test_a_missing_checkpoint_is_a_named_error(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(REPO)
    assert main(["matrix", "--quick", "--agents", "x=nope.pt", "--out", str(tmp_path / "m")]) == 2
    assert "nope.pt" in capsys.readouterr().err
    assert main(["matrix", "--quick", "--guard", "nope.yaml", "--out", str(tmp_path / "m")]) == 2
    assert "--guard nope.yaml" in capsys.readouterr().err
    assert main(["matrix", "--quick", "--guard-fallback", "--out", str(tmp_path / "m")]) == 2
    assert "--guard-fallback needs --guard" in capsys.readouterr().err


def test_spread_sets_a_spec_beside_the_twins_residual_on_its_calibration_part(monkeypatch, capsys):
    monkeypatch.chdir(REPO)
    assert main(["spread", "--spec", "beamlines/randomization_narrow.yaml", "--samples", "40"]) == 0
    out = capsys.readouterr().out
    spread, residual = (float(line.split("median")[1].split()[0]) for line in out.splitlines()[:2])
    assert 0.005 < residual < 0.05  # the 300-sample twin: ~13 um median on its calibration samples
    assert residual < spread < 0.1


def test_matrix_on_a_missing_machine_twin_names_the_command_that_makes_it(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(REPO)
    monkeypatch.setattr(Paths, "machine_twin", property(lambda self: tmp_path / "absent.yaml"))
    assert main(["matrix", "--quick", "--machine", "twin", "--out", str(tmp_path / "m")]) == 2
    err = capsys.readouterr().err
    assert "absent.yaml" in err and "rl.transfer machine-twin" in err


@pytest.mark.slow
def test_the_machine_twin_is_fitted_on_the_machine_part_only_and_judges_the_matrix(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(REPO)
    target = tmp_path / "system1_machine_twin.yaml"
    monkeypatch.setattr(Paths, "machine_twin", property(lambda self: target))
    assert main(["machine-twin", "--quick"]) == 0
    assert str(target) in capsys.readouterr().out
    fitted = yaml.safe_load(target.read_text())["calibration"]
    data = read_dataset(REPO / REFERENCE / "system1_zemax.npz", committed("system1"))
    n, split = len(data.dofs), fitted["split"]
    _, machine_rows = split_indices(n, 300)
    assert fitted["data"]["sha256"] == subset(data, machine_rows, "").sha256  # the machine part's rows, no others
    assert split["held_out_samples"] == round(0.1 * (n - 300))  # a tenth of the machine part, never the rest
    assert split["train_samples"] == 200  # --quick caps the fit
    assert 0.0 < fitted["held_out"]["wmae_mean"] < 0.8 * fitted["drawing_held_out"]["wmae_mean"]
    judged = {r["model"]: r for r in judges_report(Paths("system1", 300), limit=60)}
    assert judged["machine stand-in (twin)"]["rows"] == "the MLP's held-out rows"  # one seeded tenth for both judges
    assert judged["machine stand-in (twin)"]["wmae_mean"] < judged["drawing"]["wmae_mean"]
    assert judged["levers twin"]["wmae_mean"] < 0.5 * judged["calibrated twin"]["wmae_mean"]  # both from 300 samples
    twin = load(target)
    assert twin.dof_names == committed("system1").dof_names
    out = tmp_path / "matrix"
    agent = "checkpoints/agents/system1_paper_recipe_attention.pt"
    args = ["matrix", "--quick", "--max-k", "3", "--machine", "twin", "--agents", f"a={agent}", "--out", str(out)]
    assert main(args) == 0
    assert "machine stand-in (twin)" in (out / "matrix.md").read_text()
