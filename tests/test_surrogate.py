"""Surrogate distillation: beats a linear fit, round-trips through its checkpoint, refuses another
beamline, handles beam-lost samples, and plugs into the same environment code as the tracer."""

import numpy as np
import pytest

from optics_twin import surrogate
from optics_twin.backends import make_backend
from optics_twin.checkpoint_io import read_checkpoint, save_checkpoint
from optics_twin.errors import CheckpointError, OpticsTwinError
from rl.env import BeamlineAlign
from tests.conftest import SYSTEM1, committed


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    beamline = committed("system1")
    dofs, states, valid = surrogate.trace_samples(beamline, 3000, seed=1)
    config = surrogate.FitConfig(epochs=300, batch_size=128, lr=3e-3, seed=0)
    checkpoint = surrogate.fit(dofs, states, valid, beamline, config, {"kind": "raytrace", "samples": 3000})
    path = tmp_path_factory.mktemp("surrogate") / "s1.pt"
    save_checkpoint(path, checkpoint)
    return beamline, checkpoint, path, (dofs, states, valid)


@pytest.mark.slow
def test_small_surrogate_beats_a_linear_fit(fitted):
    _, checkpoint, path, (train_dofs, train_states, train_valid) = fitted
    held = checkpoint["heldout"]
    model = surrogate.load(path)
    predicted, pred_valid = model.predict(held["dofs"])
    # an independent linear least-squares fit of the same training samples, scored the same way
    keep = np.ones(len(train_dofs), bool)
    keep[np.random.default_rng(0).permutation(3000)[:300]] = False  # the fit's held-out rows
    x = np.column_stack([train_dofs[keep & train_valid], np.ones((keep & train_valid).sum())])
    coef, *_ = np.linalg.lstsq(x, train_states[keep & train_valid], rcond=None)
    linear = np.column_stack([held["dofs"], np.ones(len(held["dofs"]))]) @ coef
    both = held["valid"] & pred_valid
    ours = surrogate.error_report(predicted, pred_valid, held["states"], held["valid"])["wmae_mean"]
    theirs = np.abs(linear[both] - held["states"][both])
    theirs = (theirs[:, :2].mean(1) + 2 * theirs[:, 2:].mean(1)).mean()
    assert ours < theirs


@pytest.mark.slow
def test_checkpoint_round_trip_gives_the_same_predictions(fitted, tmp_path):
    _, checkpoint, path, _ = fitted
    model = surrogate.load(path)
    again = surrogate.Surrogate(read_checkpoint(path, surrogate.FORMAT, "surrogate"))
    dofs = checkpoint["heldout"]["dofs"][:50]
    assert np.array_equal(model.predict(dofs)[0], again.predict(dofs)[0])
    assert model.dof_names == committed("system1").dof_names
    assert set(checkpoint) >= {"state_mean", "state_std", "dof_low", "dof_high", "beamline_sha256", "source"}


@pytest.mark.slow
def test_beam_lost_samples_are_classified_not_regressed_as_zero(fitted):
    _, checkpoint, path, _ = fitted
    held = checkpoint["heldout"]
    assert (~held["valid"]).sum() > 50  # system1 loses the beam in ~40 % of uniform configurations
    states, valid = surrogate.load(path).predict(held["dofs"])
    assert (valid == held["valid"]).mean() > 0.95
    assert (states[~valid] == 0).all() and (states[valid, 2:] > 0).all()


@pytest.mark.slow
def test_mismatched_beamline_is_a_clear_error(fitted, tmp_path):
    _, _, path, _ = fitted
    other = tmp_path / "system1_changed.yaml"
    other.write_text(SYSTEM1.read_text().replace("radius: 948.0", "radius: 950.0"))
    with pytest.raises(CheckpointError, match="made with .*system1.yaml"):
        make_backend("surrogate", other, surrogate=path)


@pytest.mark.slow
def test_both_backends_run_through_the_same_env_code(fitted):
    _, _, path, _ = fitted
    results = {}
    for kind in ("raytrace", "surrogate"):
        env = BeamlineAlign(beamline=str(SYSTEM1), backend=kind, surrogate=str(path) if kind == "surrogate" else None)
        obs, _ = env.reset(seed=0, options={"initial_dofs": np.zeros(12), "target_dofs": np.full(12, 0.05)})
        obs, reward, *_ = env.step(np.zeros(12, np.float32))
        assert env.backend.name == kind and env.observation_space.contains(obs)
        results[kind] = obs["achieved_goal"]
    # the distilled model agrees with the tracer at nominal to well within the 0.05 mm threshold
    assert np.abs(results["raytrace"] - results["surrogate"]).max() < 0.05


def test_cli_fits_from_a_dataset_and_reports(tmp_path, capsys, reference_dir):
    out = tmp_path / "zemax.pt"
    args = ["fit", str(SYSTEM1), "--data", str(reference_dir / "system1_zemax.npz"), "--out", str(out), "--epochs", "5"]
    assert surrogate.main(args) == 0
    assert surrogate.main(["report", str(out)]) == 0
    text = capsys.readouterr().out
    for phrase in ("MAE (mm): cx", "mean WMAE error (mm)", "< 0.01 mm", "< 0.05 mm", "< 0.1 mm"):
        assert phrase in text
    assert surrogate.load(out).checkpoint["source"]["kind"] == "data"


def test_cli_errors_exit_2(tmp_path, capsys):
    assert surrogate.main(["report", str(tmp_path / "missing.pt")]) == 2
    assert "cannot read" in capsys.readouterr().err
    bad = tmp_path / "bad.npz"
    np.savez(bad, params=np.zeros((10, 3)), state=np.zeros((10, 4)))
    assert surrogate.main(["fit", str(SYSTEM1), "--data", str(bad), "--out", str(tmp_path / "x.pt")]) == 2
    assert "do not fit" in capsys.readouterr().err


def test_paper_recipe_regresses_lost_beams_as_zero_spots_and_never_says_lost():
    """The paper's code fits every row, a lost beam's zero state too: its network never reports a beam lost,
    predicts near-zero spots where the beam was lost, keeps the last epoch and regresses raw mm."""
    beamline = committed("system1")
    dofs, states, valid = surrogate.trace_samples(beamline, 1500, seed=2)
    assert 200 < (~valid).sum() < 1300  # a mixture of lost and arriving beams
    config = surrogate.FitConfig(epochs=40, batch_size=64, lr=1e-3, recipe="paper", seed=0)
    checkpoint = surrogate.fit(dofs, states, valid, beamline, config, {"kind": "raytrace", "samples": 1500})
    assert checkpoint["best_epoch"] == 39 and np.array_equal(np.asarray(checkpoint["state_mean"]), np.zeros(4))
    model = surrogate.Surrogate(checkpoint)
    predicted, predicted_valid = model.predict(dofs)
    assert predicted_valid.all()
    spot_a = states[valid, 2].mean()
    # regressed towards the zeros it was fitted to where the beam was lost, towards the spots elsewhere
    assert np.abs(predicted[~valid, 2]).mean() < 0.5 * spot_a < predicted[valid, 2].mean()
    with pytest.raises(OpticsTwinError, match="recipe 'zemax'"):
        surrogate.FitConfig(recipe="zemax")
