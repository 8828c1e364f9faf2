"""Domain randomisation: every randomised number really moves the traced spot (a randomisation that
silently does nothing is the classic bug), draws are seeded, and the environment gives every episode
its own machine."""

import numpy as np
import pytest

from optics_twin.randomize import SPEC_FIELDS, RandomizationSpec, RandomizedBackend, RandomizedBeamline, spot_spread
from optics_twin.schema import BeamlineError
from rl.env import BeamlineAlignVector
from tests.conftest import REPO, committed

SPEC = REPO / "beamlines" / "randomization.yaml"


@pytest.mark.parametrize("system", ["system1", "system2"])
def test_every_randomised_number_moves_the_spot(system):
    beamline = committed(system)
    randomized = RandomizedBeamline(beamline, RandomizationSpec.read(SPEC), n_rays=256)
    low, high = beamline.dof_bounds
    dofs = np.random.default_rng(0).uniform(0.3 * low, 0.3 * high, (6, len(low)))
    base, valid = randomized.state(dofs, np.zeros((6, randomized.model.size)))
    assert valid.all()
    still = []
    for i, name in enumerate(randomized.model.names):
        if randomized.scale[i] == 0:
            continue
        theta = np.zeros((6, randomized.model.size))
        theta[:, i] = 3 * randomized.scale[i]  # a three-sigma draw of this number alone
        moved, _ = randomized.state(dofs, theta)
        if np.abs(moved - base).max() < 1e-7:
            still.append(name)
    # numbers with no effect at all are physics, not bugs: translations of a flat mirror in its own
    # plane, rotation of a plane or a sphere about its normal, a source moved along its beam
    harmless = ("pose.fold.x", "pose.fold.tilt_z", "source.position", "tilt_z", "pose.m2.x", "pose.m3.x")
    unexplained = [n for n in still if not any(h in n for h in harmless)]
    assert not unexplained, unexplained
    assert len(randomized.randomised) > 0.8 * randomized.model.size


def test_draws_are_seeded_and_noise_is_per_reading():
    beamline = committed("system1")
    a = RandomizedBackend(beamline, RandomizationSpec.read(SPEC), seed=3, n_rays=128)
    b = RandomizedBackend(beamline, RandomizationSpec.read(SPEC), seed=3, n_rays=128)
    a.new_episodes(np.arange(4), 4)
    b.new_episodes(np.arange(4), 4)
    assert np.array_equal(a.configurations, b.configurations)
    dofs = np.zeros((4, 12))
    first, second = a.state(dofs)[0], a.state(dofs)[0]
    assert 0 < np.abs(first - second).max() < 0.05  # the same machine read twice: only the camera's jitter


def test_each_environment_gets_its_own_machine_each_episode():
    beamline = committed("system1")
    backend = RandomizedBackend(beamline, RandomizationSpec.parse({"poses": {"tilt": 0.02}}), seed=0, n_rays=128)
    envs = BeamlineAlignVector(num_envs=3, beamline=beamline, backend=backend, max_steps=2)
    envs.reset(seed=0)
    first = backend.configurations.copy()
    assert len({tuple(row) for row in first}) == 3
    for _ in range(4):  # episodes of two steps end and restart: new machines for them
        envs.step(np.zeros((3, 12)))
    assert not np.allclose(backend.configurations, first)


def test_a_spec_without_errors_spreads_nothing_and_small_errors_spread_in_proportion():
    beamline = committed("system1")
    assert np.abs(spot_spread(beamline, RandomizationSpec.parse({}), samples=64)).max() < 1e-9
    spreads = [
        np.median(spot_spread(beamline, RandomizationSpec.parse({"poses": {"tilt": t}}), samples=64))
        for t in (0.002, 0.001)
    ]
    assert spreads[0] > 0.01  # 2 mdeg on every mirror moves a 1.5 m lever's spot by tens of um
    assert 0.4 < spreads[1] / spreads[0] < 0.6  # the same draws at half the width: a linear response


@pytest.mark.parametrize(
    "raw, text",
    [
        ({"posez": {}}, "unknown group"),
        ({"poses": {"tilt": -1}}, "finite width"),
        ({"readout": {"noise": [1]}}, "4 finite"),
    ],
)
def test_bad_specs_are_named(raw, text):
    with pytest.raises(BeamlineError, match=text):
        RandomizationSpec.parse(raw, "spec.yaml")


def test_system2s_spec_is_the_narrow_spec_at_045_of_its_widths():
    """beamlines/randomization_system2.yaml claims 0.45 of randomization_narrow.yaml's optical widths
    (readout noise unchanged): on system2's twin its draws spread the spot about 0.45 times as far."""
    beamline = committed("system2_calibrated_300")
    narrow = RandomizationSpec.read(REPO / "beamlines" / "randomization_narrow.yaml")
    system2 = RandomizationSpec.read(REPO / "beamlines" / "randomization_system2.yaml")
    for group, fields in SPEC_FIELDS.items():
        for field in fields:
            if field != "noise":
                assert system2.width(group, field) == pytest.approx(0.45 * narrow.width(group, field))
    np.testing.assert_array_equal(system2.noise, narrow.noise)
    noiseless = [
        RandomizationSpec({**spec.widths, "readout": {**spec.widths["readout"], "noise": [0.0] * 4}})
        for spec in (narrow, system2)
    ]
    spreads = [np.median(spot_spread(beamline, spec, samples=64)) for spec in noiseless]
    assert 0.35 < spreads[1] / spreads[0] < 0.55
