"""The empirical size readout (detector.readout.dof_slopes): what it adds to a reading, how bad input is
named, recovery of a known motor-dependent readout, and the size-readout mode of the calibrate CLI."""

import hashlib
import json

import numpy as np
import pytest
import torch
import yaml

import optics_twin
from optics_twin.calibrate.__main__ import main as calibrate_main
from optics_twin.calibrate.model import CalibrationModel
from optics_twin.calibrate.size_readout import fit_size_readout, write_size_readout
from optics_twin.schema import BeamlineError, parse_beamline
from tests.conftest import SYSTEM1, make_beamline

TRUE_SLOPES = {"m1.tilt_y": [0.0, 0.0, 0.01, -0.05], "m2.x": [0.0, 0.0, -0.004, 0.006]}  # mm per deg, per mm


def with_readout(readout: dict) -> dict:
    raw = yaml.safe_load(SYSTEM1.read_text())
    raw["rays"] = 128
    raw["detector"]["readout"] = readout
    return raw


def test_dof_slopes_add_a_term_linear_in_the_motor_positions():
    plain = make_beamline(with_readout({"scale": [1, 1, 1, 1]}))
    sloped = make_beamline(with_readout({"dof_slopes": TRUE_SLOPES}))
    dofs = np.random.default_rng(0).uniform(*plain.dof_bounds, (64, 12))
    a, va = plain.state(dofs)
    b, vb = sloped.state(dofs)
    assert np.array_equal(va, vb) and va.sum() > 20
    expected = a + sum(np.outer(dofs[:, plain.dof_names.index(n)], s) for n, s in TRUE_SLOPES.items())
    assert np.allclose(b[va], expected[va], atol=1e-14)
    assert (b[~va] == 0).all()  # a lost beam still reads zero, not a slope
    # the calibration model (and so domain randomisation) reads the same
    model = CalibrationModel(sloped, groups=("readout",), n_rays=128)
    states, _ = model.states(model.zeros(), torch.as_tensor(dofs))
    assert np.allclose(states.numpy(), b, atol=1e-12)
    assert plain.sha256 != sloped.sha256


def test_a_readout_without_dof_slopes_hashes_as_before_the_field_existed():
    raw = with_readout({"scale": [1, 1, 1.1, 1], "offset": [0, 0, 0.01, 0]})
    spec = parse_beamline(raw, "x.yaml")
    model = spec.model_dump(
        mode="json", exclude={"name": True, "description": True, "calibration": True}, warnings=False
    )
    model["detector"].pop("facing"), model["detector"].pop("along_beam"), model["detector"]["readout"].pop("dof_slopes")
    model["detector"].pop("square_to_beam")  # fields added later still: unset, they hash as if absent
    model["detector"]["readout"].pop("centre"), model["source"].pop("waist_after")
    for element in model["elements"]:
        for later in ("along_beam", "grazing", "square_to_beam", "slope_error"):
            element.pop(later)
    old = hashlib.sha256(json.dumps(model, sort_keys=True, separators=(",", ":")).encode()).hexdigest()
    assert make_beamline(raw).sha256 == old


@pytest.mark.parametrize(
    "slopes, message",
    [
        ({"m9.x": [0, 0, 0.1, 0]}, "'m9.x' is not a DOF"),
        ({"m1.x": [0, 0, float("nan"), 0]}, "dof_slopes"),
        ({"m1.x": [0, 0, 0.1]}, "dof_slopes"),
    ],
)
def test_bad_dof_slopes_are_named(slopes, message):
    with pytest.raises(BeamlineError, match=message) as error:
        make_beamline(with_readout({"dof_slopes": slopes}))
    assert "readout" in str(error.value)


def samples_of(beamline, n: int, seed: int, noise: float = 0.0):
    rng = np.random.default_rng(seed)
    dofs = rng.uniform(*beamline.dof_bounds, (n, 12))
    states, valid = beamline.state(dofs)
    return dofs, states + noise * rng.standard_normal(states.shape) * valid[:, None], valid


def test_fit_recovers_a_known_motor_dependent_size_readout():
    """Samples from a twin whose camera reports sizes with known slopes and offset (and a little noise):
    fitted on the plain twin, the slopes and offset come back, and held-out sizes agree."""
    truth = make_beamline(with_readout({"offset": [0, 0, 0.01, -0.02], "dof_slopes": TRUE_SLOPES}))
    plain = make_beamline(with_readout({}))
    dofs, states, valid = samples_of(truth, 300, seed=1, noise=5e-4)
    fit = fit_size_readout(plain, dofs, states, valid)
    assert fit.offset == pytest.approx([0.01, -0.02], abs=5e-4)
    for name, slopes in TRUE_SLOPES.items():
        assert fit.slopes[:, plain.dof_names.index(name)] == pytest.approx(slopes[2:], abs=1.5e-3)
    others = [k for k, n in enumerate(plain.dof_names) if n not in TRUE_SLOPES]
    assert np.abs(fit.slopes[:, others]).max() < 1.5e-3
    assert fit.residual_after < 0.1 * fit.residual_before
    raw = write_size_readout(plain.spec.model_dump(mode="json", exclude_none=True, warnings=False), plain, fit)
    fitted = make_beamline(raw)
    test_dofs, test_states, test_valid = samples_of(truth, 100, seed=2)
    predicted, ok = fitted.state(test_dofs)
    both = ok & test_valid
    assert np.abs(predicted[both] - test_states[both])[:, 2:].mean() < 1e-3


def calibrated_file(tmp_path, data_path, holdout=0.25):
    """A beamline file with the calibration block that optics_twin.calibrate writes (the geometry: the drawing)."""
    raw = with_readout({})
    raw["calibration"] = {
        "from": {"file": str(SYSTEM1), "physics_sha256": "0" * 64},
        "data": {"file": str(data_path), "sha256": hashlib.sha256(data_path.read_bytes()).hexdigest()},
        "split": {"holdout": holdout, "seed": 0, "max_samples": None, "fitted_samples": 0},
        "fitted": {"groups": [], "parameters": 0},
        "drawing_held_out": {"wmae_mean": 1.0},
        "date": "2026-12-14",
    }
    raw["calibration"]["data"]["convention"] = "offsets"
    path = tmp_path / "calibrated.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def test_cli_refits_the_size_readout_of_a_calibrated_file(tmp_path, capsys):
    truth = make_beamline(with_readout({"dof_slopes": TRUE_SLOPES}))
    dofs, states, _ = samples_of(truth, 160, seed=3)
    data = tmp_path / "samples.npz"
    np.savez(data, params=dofs, state=states)
    out = tmp_path / "refitted.yaml"
    assert (
        calibrate_main(["size-readout", str(calibrated_file(tmp_path, data)), "--data", str(data), "--out", str(out)])
        == 0
    )
    printed = capsys.readouterr().out
    assert "with size readout, held out" in printed
    refitted = optics_twin.load(out)
    assert refitted.readout_slopes[3, refitted.dof_names.index("m1.tilt_y")] == pytest.approx(-0.05, abs=2e-3)
    c = refitted.spec.calibration
    assert c["held_out"]["wmae_mean"] < 0.2 * c["size_readout"]["geometry_only_held_out"]["wmae_mean"]
    assert "empirical size correction" in out.read_text().split("name:")[0]  # said in the header


def test_cli_size_readout_refuses_a_file_not_calibrated_on_the_data(tmp_path, capsys):
    data = tmp_path / "samples.npz"
    dofs, states, _ = samples_of(make_beamline(with_readout({})), 40, seed=4)
    np.savez(data, params=dofs, state=states)
    code = calibrate_main(["size-readout", str(SYSTEM1), "--data", str(data), "--out", str(tmp_path / "x.yaml")])
    assert code == 2
    err = capsys.readouterr().err
    assert "not calibrated on" in err and "system1.yaml" in err
    assert not (tmp_path / "x.yaml").exists()
