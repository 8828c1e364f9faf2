"""The shipped paper beamlines: the beam arrives whole at nominal, the state's scales are the
reference data's, and (when data/reference is present) the centre's sensitivities match it."""

import numpy as np
import pytest

from benchmarks.compare_reference import linear_slopes
from optics_twin.reference import load_dataset
from tests.conftest import committed

SYSTEMS = {
    # name: (convention, 95th percentile of |cx|, |cy| (mm), mean semi-axes a, b (mm)), from the reference
    "system1": ("offsets", (2.24, 2.01), (0.121, 0.105)),
    "system2": ("absolute", (8.07, 2.52), (0.61, 0.24)),
}


def load(name):
    return committed(name)


def random_states(beamline, n=1500, seed=0):
    low, high = beamline.dof_bounds
    dofs = np.random.default_rng(seed).uniform(low, high, (n, len(low)))
    return (dofs, *beamline.state(dofs))


@pytest.mark.parametrize("name", SYSTEMS)
def test_nominal_beam_arrives_whole_at_the_centre(name):
    spot = load(name).spot()
    assert spot.stats.valid[0]
    assert sum(int(c[0]) for c in spot.lost.values()) == 0
    assert np.abs(spot.stats.state[0, :2].numpy()).max() < 0.01


def test_dof_counts_and_ranges_are_the_papers():
    s1, s2 = load("system1"), load("system2")
    assert len(s1.dof_names) == 12 and len(s2.dof_names) == 30
    assert s1.dof_names[:2] == ["m1.x", "m1.y"] and s1.dof_names[-1] == "m2.tilt_z"
    low, high = s1.dof_bounds
    assert np.allclose(high, [1, 1, 1, 0.5, 0.5, 0.5] * 2) and np.allclose(low, -high)
    low, high = s2.dof_bounds
    assert np.allclose(high, [2, 2, 2, 0.1, 0.1, 0.1] * 5) and np.allclose(low, -high)


@pytest.mark.parametrize("name", SYSTEMS)
def test_state_scales_match_the_papers(name):
    _, (span_x, span_y), (mean_a, mean_b) = SYSTEMS[name]
    dofs, states, valid = random_states(load(name))
    assert valid.mean() > 0.5  # most configurations keep the beam on the sensor
    s = states[valid]
    # system2's cy spreads ~45 % wider than the reference's: its collimator's y decentre steers the
    # beam, which the reference's barely does (docs/beamlines.md); hence the 0.5 tolerance
    assert np.percentile(np.abs(s[:, 0]), 95) == pytest.approx(span_x, rel=0.5)
    assert np.percentile(np.abs(s[:, 1]), 95) == pytest.approx(span_y, rel=0.5)
    assert s[:, 2].mean() == pytest.approx(mean_a, rel=0.15)
    assert s[:, 3].mean() == pytest.approx(mean_b, rel=0.15)


@pytest.mark.parametrize("name", SYSTEMS)
def test_centre_sensitivities_match_the_reference_data(name, reference_dir):
    beamline = load(name)
    convention = SYSTEMS[name][0]
    ref_dofs, ref_states, ref_valid = load_dataset(reference_dir / f"{name}_zemax.npz", beamline, convention)
    dofs, states, valid = random_states(beamline)
    for k in (0, 1):
        ours, _ = linear_slopes(dofs[valid], states[valid, k])
        theirs, _ = linear_slopes(ref_dofs[ref_valid], ref_states[ref_valid, k])
        # the DOFs that move the spot most in the reference: same sign, within 40 %
        strong = np.abs(theirs) > 0.15 * np.abs(theirs).max()
        assert strong.sum() >= 2
        assert np.all(np.sign(ours[strong]) == np.sign(theirs[strong])), beamline.dof_names
        assert np.allclose(ours[strong], theirs[strong], rtol=0.4)
