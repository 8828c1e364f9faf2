"""The tracer's contract: batching, autograd, determinism, losses per element, paths, precision."""

import numpy as np
import pytest
import torch

import optics_twin
from tests.conftest import REPO, collimated_onto, make_beamline

SYSTEMS = [REPO / "beamlines" / "system1.yaml", REPO / "beamlines" / "system2.yaml"]


def random_dofs(beamline, n, seed=0, scale=0.3):
    low, high = beamline.dof_bounds
    return np.random.default_rng(seed).uniform(low, high, (n, len(low))) * scale


@pytest.mark.parametrize("path", SYSTEMS, ids=lambda p: p.stem)
def test_one_at_a_time_equals_all_at_once(path):
    beamline = optics_twin.load(path)
    dofs = random_dofs(beamline, 6)
    together, valid_together = beamline.state(dofs, n_rays=512)
    for k in range(len(dofs)):
        alone, valid_alone = beamline.state(dofs[k : k + 1], n_rays=512)
        assert valid_alone[0] == valid_together[k]
        assert np.array_equal(alone[0], together[k])


@pytest.mark.parametrize("path", SYSTEMS, ids=lambda p: p.stem)
def test_autograd_gradient_matches_finite_difference(path):
    beamline = optics_twin.load(path)
    x0 = random_dofs(beamline, 1, seed=1, scale=0.1)
    dofs = torch.tensor(x0, requires_grad=True)
    states, valid = beamline.state(dofs, n_rays=1024)
    assert valid.all()
    weights = torch.tensor([1.0, -0.5, 3.0, 2.0], dtype=torch.float64)  # exercise every state component
    (states[0] @ weights).backward()
    grad = dofs.grad[0].numpy()
    h = 1e-6
    for j in range(x0.shape[1]):
        plus, minus = x0.copy(), x0.copy()
        plus[0, j] += h
        minus[0, j] -= h
        fd = ((beamline.state(plus, n_rays=1024)[0] - beamline.state(minus, n_rays=1024)[0]) @ weights.numpy())[0]
        assert grad[j] == pytest.approx(fd / (2 * h), rel=1e-4, abs=1e-6), beamline.dof_names[j]


def test_same_config_same_state_bit_for_bit_and_seeds():
    beamline = optics_twin.load(SYSTEMS[1])
    dofs = random_dofs(beamline, 3, seed=2)
    assert np.array_equal(beamline.state(dofs)[0], optics_twin.load(SYSTEMS[1]).state(dofs)[0])
    a = beamline.state(dofs, seed=5)[0]
    assert np.array_equal(a, beamline.state(dofs, seed=5)[0])
    assert not np.array_equal(a, beamline.state(dofs, seed=6)[0])


def test_beam_lost_is_reported_with_the_element_that_clipped_it():
    beamline = optics_twin.load(SYSTEMS[0])
    spot = beamline.spot(offsets=beamline.offsets_from_settings({"m1.tilt_x": 3.0}))
    assert not spot.stats.valid[0]
    assert torch.isfinite(spot.stats.state).all()
    assert sum(int(c[0]) for c in spot.lost.values()) == spot.launched - int(spot.stats.arrived[0])
    # 3 degrees on m1 walks the beam ~12 mm across m2's 25.4 mm aperture: some rays are lost there
    spot = beamline.spot(offsets=beamline.offsets_from_settings({"m1.tilt_x": 1.3}))
    assert int(spot.lost["m2"][0]) > 0


def test_aperture_clips_the_expected_fraction():
    # a 2 mm (1/e^2 radius) Gaussian on a 2 mm diameter aperture passes 1 - exp(-2 r^2/w^2) = 39.3 %
    mirror = {
        "name": "m",
        "type": "plane",
        "pose": {"z": 100},
        "facing": "-z",
        "aperture": {"diameter": 2.0},
        "fixed": True,
    }
    bl = make_beamline(collimated_onto(mirror, {"z": 50}, waist=2.0, rays=2**14))
    spot = bl.spot()
    passed = 1 - int(spot.lost["m"][0]) / spot.launched
    assert passed == pytest.approx(1 - np.exp(-2 * 1.0**2 / 2.0**2), abs=3e-3)


def test_light_on_the_back_of_a_mirror_is_lost():
    mirror = {
        "name": "m",
        "type": "plane",
        "pose": {"z": 100},
        "facing": "+z",  # faces away from the beam
        "aperture": {"diameter": 25.4},
        "fixed": True,
    }
    bl = make_beamline(collimated_onto(mirror, {"z": 50}))
    spot = bl.spot()
    assert int(spot.lost["m"][0]) == spot.launched and not spot.stats.valid[0]


def test_paths_start_at_source_and_end_on_detector():
    beamline = optics_twin.load(SYSTEMS[1])
    result = beamline.trace(paths=True, n_rays=64)
    assert result.paths.shape == (1, 64, len(beamline.mirrors) + 2, 3)
    o, _ = beamline.rays(64)
    assert torch.allclose(result.paths[0, :, 0], o.T)
    assert torch.allclose(result.paths[0, :, 1, 2], torch.full((64,), 100.0, dtype=torch.float64), atol=1.0)
    assert result.arrived.all()


def test_float32_agrees_with_float64():
    beamline = optics_twin.load(SYSTEMS[1])
    dofs = random_dofs(beamline, 4, seed=3)
    s64, v64 = beamline.state(dofs)
    s32, v32 = beamline.state(dofs, dtype=torch.float32)
    assert np.array_equal(v64, v32)
    assert np.abs(s64 - s32).max() < 5e-4  # 0.5 um


def test_wrong_dof_shape_is_a_clear_error():
    beamline = optics_twin.load(SYSTEMS[0])
    with pytest.raises(ValueError, match=r"shape \(n, 12\)"):
        beamline.state(np.zeros((2, 5)))


@pytest.mark.parametrize("path", SYSTEMS, ids=lambda p: p.stem)
def test_one_trace_read_through_a_smaller_camera_equals_tracing_with_that_camera(path):
    beamline = optics_twin.load(path)
    detector = beamline.spec.detector
    half = (detector.width / 2, detector.height / 2)  # mm: a sensor a quarter the area, centred alike
    small = optics_twin.Beamline(
        beamline.spec.model_copy(
            update={"detector": detector.model_copy(update={"width": half[0], "height": half[1], "pixels": None})}
        )
    )
    dofs = random_dofs(beamline, 40, seed=1, scale=1.0)  # the full ranges: some spots cut or off the small one
    (seen, seen_valid), (whole, whole_valid) = beamline.state_on_sensors(dofs, [half, None], n_rays=512)
    alone, alone_valid = small.state(dofs, n_rays=512)
    assert 0 < alone_valid.sum() < whole_valid.sum()
    assert np.array_equal(seen_valid, alone_valid) and np.array_equal(seen, alone)
    own, own_valid = beamline.state(dofs, n_rays=512)
    assert np.array_equal(whole_valid, own_valid) and np.array_equal(whole, own)
    with pytest.raises(ValueError, match="within its detector"):
        beamline.state_on_sensors(dofs, [(2 * detector.width, detector.height)])
    empty = beamline.state_on_sensors(np.zeros((0, len(beamline.dofs))), [half, None])
    assert [(s.shape, v.shape) for s, v in empty] == [((0, 4), (0,))] * 2
