"""The camera's "beam lost" threshold fitted to measurements (optics_twin.calibrate.lost_threshold)."""

import numpy as np
import pytest

import optics_twin
from optics_twin.calibrate import read_dataset, training_rows
from optics_twin.calibrate.__main__ import main as calibrate_main
from optics_twin.calibrate.lost_threshold import arrived_fraction, fit_lost_threshold, with_lost_threshold
from tests.conftest import SYSTEM1, make_beamline
from tests.test_size_readout import calibrated_file, samples_of, with_readout

TRUE_FRACTION = 0.6


@pytest.fixture
def measured(tmp_path):
    """Samples of system1 whose camera gives up below 60 % of the beam (uniform DOFs: many spots cut by the
    sensor's edge), and a calibrated file of the drawing, whose camera gives up only below 5 %."""
    raw = with_readout({})
    raw["detector"]["min_arrived_fraction"] = TRUE_FRACTION
    dofs, states, valid = samples_of(make_beamline(raw), 400, seed=5)
    data = tmp_path / "samples.npz"
    np.savez(data, params=dofs, state=states)
    return data, calibrated_file(tmp_path, data), valid


def test_arrived_fraction_is_the_share_of_rays_on_the_sensor(measured):
    data, calibrated, valid = measured
    beamline = optics_twin.load(calibrated)
    flux = arrived_fraction(beamline, read_dataset(data, beamline).dofs)
    assert ((flux >= 0) & (flux <= 1)).all()
    assert (flux[valid] >= TRUE_FRACTION).all()  # the truth's camera saw these: at least 60 % arrived
    assert (flux[~valid] < TRUE_FRACTION).all()
    assert ((flux > 0.05) & (flux < TRUE_FRACTION)).sum() > 10  # spots cut short that the drawing still reads


def test_fit_recovers_the_cameras_threshold_and_predicts_held_out_losses(measured):
    data, calibrated, valid = measured
    beamline = optics_twin.load(calibrated)
    dataset = read_dataset(data, beamline)
    train, held = training_rows(beamline, dataset)
    fit = fit_lost_threshold(beamline, dataset, train, held, max_false=0.0)
    assert fit.fraction >= TRUE_FRACTION and fit.caught_fitted == 1.0 and fit.false_fitted == 0.0
    before = beamline.state(dataset.dofs[held])[1]
    after = with_lost_threshold(beamline, fit.fraction).state(dataset.dofs[held])[1]
    assert (before != valid[held]).sum() >= 3  # the drawing's camera reads spots the truth's did not
    assert (after == valid[held]).mean() >= 0.98


def test_a_false_alarm_cap_is_kept_on_the_fitted_samples(measured):
    data, calibrated, _ = measured
    beamline = optics_twin.load(calibrated)
    dataset = read_dataset(data, beamline)
    train, held = training_rows(beamline, dataset)
    for cap in (0.0, 0.05, 0.2):
        fit = fit_lost_threshold(beamline, dataset, train, held, max_false=cap)
        assert fit.false_fitted <= cap
    with pytest.raises(ValueError, match="max_false"):
        fit_lost_threshold(beamline, dataset, train, held, max_false=1.5)


def test_cli_writes_the_threshold_and_its_provenance(measured, tmp_path, capsys):
    data, calibrated, _ = measured
    out = tmp_path / "with_threshold.yaml"
    argv = ["lost-threshold", str(calibrated), "--data", str(data), "--out", str(out), "--max-false", "0"]
    assert calibrate_main(argv) == 0
    assert "beam lost below" in capsys.readouterr().out
    written = optics_twin.load(out)
    assert written.spec.detector.min_arrived_fraction >= TRUE_FRACTION
    provenance = written.spec.calibration["lost_threshold"]
    assert provenance["fitted"]["caught"] == 1.0 and provenance["max_false"] == 0.0
    assert "lost-threshold" in provenance["command"]
    held_out = written.spec.calibration["held_out"]  # the file's held-out figures are its new camera's
    assert held_out["lost_in_data"] == held_out["lost_in_data_and_model"] > 0


def test_cli_refuses_a_file_not_calibrated_on_the_data_and_a_bad_cap(measured, tmp_path, capsys):
    data, calibrated, _ = measured
    out = tmp_path / "x.yaml"
    assert calibrate_main(["lost-threshold", str(SYSTEM1), "--data", str(data), "--out", str(out)]) == 2
    assert "not calibrated on" in capsys.readouterr().err
    with pytest.raises(SystemExit) as refused:
        calibrate_main(["lost-threshold", str(calibrated), "--data", str(data), "--out", str(out), "--max-false", "2"])
    assert refused.value.code == 2 and "--max-false" in capsys.readouterr().err
    assert not out.exists()
