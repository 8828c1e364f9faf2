"""Placing elements by distance along the beam (as Zemax coordinate breaks do), and moving along it."""

import numpy as np
import pytest
import torch

from optics_twin.beamline import load
from optics_twin.schema import BeamlineError
from rl.checkpoints import load_agent
from tests.conftest import REPO, committed

# a periscope worked by hand (docs/beamline-yaml.md's worked example): the beam leaves the origin
# along +z; m1 at z = 100 (normal Rx(-45) z) turns it to -y; m2, 50 mm further, turns it back to +z;
# the camera is 30 mm after m2. So m2 sits at (0, -50, 100) and the camera at (0, -50, 130).
PERISCOPE = """
name: periscope
source: {type: gaussian, position: [0, 0, 0], direction: [0, 0, 1], waist: 0.5, divergence: 0.01}
elements:
  - {name: m1, type: plane, pose: {z: 100, tilt_x: -45}, facing: -z, aperture: {diameter: 25}, fixed: true}
  - {name: m2, type: plane, along_beam: 50, pose: {tilt_x: -45}, aperture: {diameter: 25},
     adjust: {tilt_x: [-0.5, 0.5]}}
detector: {along_beam: 30, width: 10, height: 10, facing: -z}
rays: 256
"""


def write(tmp_path, text, name="periscope.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_elements_placed_along_the_beam_sit_where_the_hand_calculation_puts_them(tmp_path):
    beamline = load(write(tmp_path, PERISCOPE))
    np.testing.assert_allclose(beamline.nominal_poses[1, :3], [0, -50, 100], atol=1e-12)
    np.testing.assert_allclose(beamline.detector_pose[:3], [0, -50, 130], atol=1e-12)
    state, valid = beamline.state(torch.zeros(1, 1, dtype=torch.float64))
    assert bool(valid[0])
    np.testing.assert_allclose(state[0, :2].numpy(), [0, 0], atol=2e-3)  # centred, to the 256 rays' sampling
    # a tilt of m2 by theta deflects the beam by 2 theta: 30 mm on, the spot moves 30 tan(2 theta)
    theta = 0.2
    moved, _ = beamline.state(torch.tensor([[theta]], dtype=torch.float64))
    assert abs(abs(float(moved[0, 1] - state[0, 1])) - 30 * np.tan(np.radians(2 * theta))) < 1e-6


def test_pose_numbers_add_to_the_placement_on_the_beam(tmp_path):
    text = PERISCOPE.replace("detector: {along_beam: 30,", "detector: {along_beam: 30, pose: {x: 1.5},")
    beamline = load(write(tmp_path, text))
    np.testing.assert_allclose(beamline.detector_pose[:3], [1.5, -50, 130], atol=1e-12)


def test_set_along_moves_an_element_along_the_beam_arriving_at_it(tmp_path):
    beamline = load(write(tmp_path, PERISCOPE))
    offsets = beamline.offsets_from_settings({"m2.along": 5.0, "detector.along": -2.0})
    np.testing.assert_allclose(offsets[1, :3], [0, -5, 0], atol=1e-12)  # the beam arrives at m2 along -y
    np.testing.assert_allclose(offsets[2, :3], [0, 0, -2], atol=1e-12)
    # a focus scan on system1 (a converging beam): the spot grows on both sides of best focus
    system1 = committed("system1")
    sizes = []
    for along in (-20.0, 0.0, 20.0):
        spot = system1.spot(offsets=system1.offsets_from_settings({"detector.along": along}))
        sizes.append(float(spot.stats.state[0, 2:].sum()))
    direction = system1.beam_directions()[-1]
    np.testing.assert_allclose(
        system1.offsets_from_settings({"detector.along": 3.0})[-1, :3], 3.0 * direction, atol=1e-12
    )
    assert np.linalg.norm(direction) == pytest.approx(1.0)
    assert len(set(np.round(sizes, 6))) == 3  # moving along the beam changes the spot: it is not a no-op


def test_a_chief_ray_lost_before_the_element_is_a_named_error(tmp_path):
    text = PERISCOPE.replace(
        "aperture: {diameter: 25}, fixed: true", "aperture: {diameter: 5, center: [20, 0]}, fixed: true"
    )
    with pytest.raises(BeamlineError, match=r"element 'm2', field 'along_beam'.*lost at 'm1'"):
        load(write(tmp_path, text))


def test_existing_files_keep_their_physics_hash():
    _, saved = load_agent(REPO / "checkpoints" / "agents" / "system1_paper_recipe_attention.pt")
    assert committed("system1").matches(saved["beamline_sha256"])


def test_the_beam_directions_stop_where_the_chief_ray_is_lost(tmp_path):
    text = PERISCOPE.replace(
        "aperture: {diameter: 25},\n     adjust", "aperture: {diameter: 2, center: [10, 0]},\n     adjust"
    ).replace("detector: {along_beam: 30,", "detector: {pose: {y: -50, z: 130},")
    beamline = load(write(tmp_path, text))
    directions = beamline.beam_directions()
    np.testing.assert_allclose(directions[0], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(directions[1], [0, -1, 0], atol=1e-12)  # it still arrives at m2 ...
    assert np.isnan(directions[2]).all()  # ... which loses it: nothing reaches the camera
    with pytest.raises(BeamlineError, match="does not reach"):
        beamline.offsets_from_settings({"detector.along": 1.0})
