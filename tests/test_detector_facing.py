"""A camera is one-sided: the detector's ``facing`` says which side is the sensor, light from behind is lost."""

import pytest
import torch
import yaml

from optics_twin.beamline import load
from optics_twin.schema import BeamlineError
from optics_twin.trace import spot_report
from rl.checkpoints import load_agent
from tests.conftest import REPO, SYSTEM1, SYSTEM2, committed


def with_facing(tmp_path, source, facing):
    raw = yaml.safe_load(source.read_text())
    raw["detector"]["facing"] = facing
    path = tmp_path / f"{source.stem}_{facing}.yaml".replace("+", "p").replace("-", "m")
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return load(path)


@pytest.mark.parametrize("source, lit", [(SYSTEM1, "+z"), (SYSTEM2, "-z")])
def test_light_from_behind_a_one_sided_sensor_is_lost_and_from_the_front_counts(tmp_path, source, lit):
    nominal = load(source)
    # the side the light reaches, found from the geometry: the chief ray's direction against the sensor's normal
    assert spot_report(nominal, {})["sensor"] == {"facing": None, "lit_side": lit}

    front = with_facing(tmp_path, source, lit)
    state, valid = front.state(torch.zeros(1, len(front.dof_names), dtype=torch.float64))
    ref_state, ref_valid = nominal.state(torch.zeros(1, len(nominal.dof_names), dtype=torch.float64))
    assert bool(valid[0]) and torch.equal(state, ref_state) and torch.equal(valid, ref_valid)

    back = with_facing(tmp_path, source, "-z" if lit == "+z" else "+z")
    report = spot_report(back, {})
    assert report["beam_lost"] and report["rays"]["arrived"] == 0
    assert report["lost_why"]["detector"] == {"reached the back of the sensor": report["rays"]["launched"]}


def test_a_beam_off_the_sensor_area_is_still_missed_not_from_behind(tmp_path):
    front = with_facing(tmp_path, SYSTEM1, "+z")
    report = spot_report(front, {"m1.tilt_x": 1.0})  # 7 mm/deg against a 4 mm tall sensor
    assert report["beam_lost"]
    assert set(report["lost_why"]["detector"]) == {"missed the sensor"}


def test_unset_facing_keeps_the_physics_hash_of_existing_agents_and_a_set_one_changes_it(tmp_path):
    nominal = committed("system1")
    _, saved = load_agent(REPO / "checkpoints" / "agents" / "system1_paper_recipe_attention.pt")
    assert nominal.matches(saved["beamline_sha256"])
    facing = with_facing(tmp_path, SYSTEM1, "+z")
    assert facing.sha256 != nominal.sha256


def test_a_bad_facing_names_the_detector_field(tmp_path):
    raw = yaml.safe_load(SYSTEM1.read_text())
    raw["detector"]["facing"] = "up"
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    with pytest.raises(BeamlineError, match=r"detector.*facing"):
        load(path)
