"""Clear apertures fitted to where the data lost the beam (optics_twin.calibrate.apertures)."""

import numpy as np
import pytest
import yaml

import optics_twin
from optics_twin.calibrate import read_dataset, training_rows
from optics_twin.calibrate.__main__ import main as calibrate_main
from optics_twin.calibrate.apertures import (
    ApertureModel,
    ApertureSettings,
    drawing_apertures,
    fit_apertures,
    footprints,
    with_apertures,
)
from optics_twin.calibrate.lost_threshold import fit_lost_threshold, with_lost_threshold
from optics_twin.calibrate.model import PriorWidths
from optics_twin.errors import UsageError
from tests.conftest import make_beamline
from tests.test_size_readout import calibrated_file, samples_of, with_readout

TRUE_M2 = {"diameter": 15.0, "center": [1.0, -0.8]}  # mm; the file's drawing says 16 mm, centred
CAMERA = 0.9  # the truth's camera reports the beam lost below 90 % of it


SENSOR = {"width": 15.36, "height": 12.288}  # mm, 3x system1's: most losses are m2's, so they place it


def drawing(m2: dict) -> dict:
    raw = with_readout({})
    raw["elements"][2]["aperture"] = m2
    raw["detector"].update(SENSOR, min_arrived_fraction=CAMERA)
    return raw


@pytest.fixture
def measured(tmp_path):
    return cut_samples(tmp_path)


def cut_samples(tmp_path):
    """Samples of system1 whose m2 is smaller and off-centre, and a calibrated file of the drawing."""
    assert drawing(TRUE_M2)["elements"][2]["name"] == "m2"
    dofs, states, valid = samples_of(make_beamline(drawing(TRUE_M2)), 400, seed=5)
    data = tmp_path / "samples.npz"
    np.savez(data, params=dofs, state=states)
    path = calibrated_file(tmp_path, data)
    raw = yaml.safe_load(path.read_text())
    raw["elements"][2]["aperture"] = {"diameter": 16.0}
    raw["detector"].update(SENSOR)
    path.write_text(yaml.safe_dump(raw))
    return data, path, valid


def test_a_footprint_outside_the_aperture_is_what_the_tracer_stops():
    """The footprints (traced with apertures opened up) and the model's hard edge agree with the tracer's
    own verdict, ray by ray, at the file's apertures."""
    beamline = make_beamline(drawing(TRUE_M2))
    dofs = np.random.default_rng(2).uniform(*beamline.dof_bounds, (40, 12))
    hits = footprints(beamline, dofs)
    model = ApertureModel(drawing_apertures(beamline), PriorWidths())
    through = (model.outside(hits) <= 0).all(1).numpy()
    arrived = beamline.trace(dofs).arrived.numpy()
    assert (through == arrived).mean() > 0.999 and (~arrived).sum() > 100


def test_fit_recovers_a_smaller_off_centre_mirror_and_predicts_held_out_losses(measured):
    data, calibrated, valid = measured
    beamline = optics_twin.load(calibrated)
    dataset = read_dataset(data, beamline)
    train, held = training_rows(beamline, dataset)
    fit = fit_apertures(beamline, dataset, train, settings=ApertureSettings(steps=300, fraction=CAMERA))
    m2 = fit.apertures["m2"]
    assert m2["diameter"] == pytest.approx(TRUE_M2["diameter"], abs=0.2)
    assert m2["center"] == pytest.approx(TRUE_M2["center"], abs=0.2)
    assert fit.apertures["detector"] == pytest.approx(SENSOR, rel=0.03)
    only_threshold = with_lost_threshold(beamline, fit_lost_threshold(beamline, dataset, train, held, 0.02).fraction)
    fitted = with_apertures(beamline, fit.apertures)
    with_both = with_lost_threshold(fitted, fit_lost_threshold(fitted, dataset, train, held, 0.02).fraction)
    right_before = (only_threshold.state(dataset.dofs[held])[1] == valid[held]).mean()
    right_after = (with_both.state(dataset.dofs[held])[1] == valid[held]).mean()
    assert right_after >= 0.97 and right_after > right_before + 0.03


def test_a_shape_can_be_changed_and_a_bad_one_is_named(measured):
    _, calibrated, _ = measured
    beamline = optics_twin.load(calibrated)
    square = drawing_apertures(beamline, {"m2": "rectangle"})["m2"]
    assert square == {"width": 16.0, "height": 16.0, "center": [0.0, 0.0]}
    with pytest.raises(UsageError, match="no element 'm9'"):
        drawing_apertures(beamline, {"m9": "rectangle"})
    with pytest.raises(UsageError, match="m2=oval"):
        drawing_apertures(beamline, {"m2": "oval"})


def test_cli_writes_apertures_threshold_and_provenance(measured, tmp_path, capsys):
    data, calibrated, _ = measured
    out = tmp_path / "with_apertures.yaml"
    argv = ["apertures", str(calibrated), "--data", str(data), "--out", str(out), "--steps", "200"]
    assert calibrate_main(argv) == 0
    said = capsys.readouterr().out
    assert "m2: {'diameter': 16.0" in said and "beam lost below" in said
    written = optics_twin.load(out)
    assert written.spec.elements[2].aperture.diameter == pytest.approx(15.0, abs=0.5)
    provenance = written.spec.calibration["apertures"]
    assert provenance["drawing"]["m2"]["diameter"] == 16.0 and "apertures" in provenance["command"]
    threshold = written.spec.calibration["lost_threshold"]["min_arrived_fraction"]
    assert threshold == written.spec.detector.min_arrived_fraction
    bad = ["apertures", str(calibrated), "--data", str(data), "--out", str(tmp_path / "x.yaml"), "--shape", "m9=circle"]
    assert calibrate_main(bad) == 2
    assert "m9" in capsys.readouterr().err and not (tmp_path / "x.yaml").exists()
    with pytest.raises(SystemExit) as refused:
        calibrate_main(bad[:-1] + ["m2"])
    assert refused.value.code == 2 and "ELEMENT=circle" in capsys.readouterr().err
