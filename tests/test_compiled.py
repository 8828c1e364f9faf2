"""The compiled spot-state path gives the eager tracer's answers (it is only faster).

Each test compiles one batch size (20-40 s on the 2-core CI machine), so the cases are few and each
checks much: padding, a batch cut into pieces, a lost beam, the detector's readout, numpy and torch.
"""

import numpy as np
import pytest
import torch

import optics_twin
from optics_twin.compiled import CompiledStates
from optics_twin.errors import BeamlineError
from tests.conftest import REPO, committed

pytestmark = pytest.mark.slow  # the inner loop is pytest -m "not slow"


@pytest.mark.parametrize("name", ["system1.yaml", "system2_calibrated_300.yaml", "system1_levers.yaml"])
def test_compiled_states_equal_the_eager_tracers(name):
    beamline = optics_twin.load(REPO / "beamlines" / name)
    fast = CompiledStates(beamline, n_rays=256, buckets=(4,))
    low, high = beamline.dof_bounds
    dofs = np.random.default_rng(0).uniform(low / 4, high / 4, (6, len(low)))  # pieces of 4, and 2 padded to 4
    dofs[4] = 50 * high  # far outside the ranges: the beam is lost
    states, valid = fast(dofs)
    expected, expected_valid = beamline.state(dofs, n_rays=256)
    assert not expected_valid[4] and expected_valid.sum() >= 4
    np.testing.assert_array_equal(valid, expected_valid)
    np.testing.assert_allclose(states, expected, rtol=0, atol=1e-12)  # mm
    assert states[4].tolist() == [0.0] * 4

    one, one_valid = fast(torch.as_tensor(dofs[1]))  # a single torch vector: torch out, no batch axis
    assert isinstance(one, torch.Tensor) and one.shape == (4,) and bool(one_valid)
    np.testing.assert_allclose(one.numpy(), expected[1], rtol=0, atol=1e-12)


def test_gradients_are_kept_by_handing_over_to_the_eager_tracer():
    beamline = committed("system1")
    fast = CompiledStates(beamline, n_rays=64)
    dofs = torch.zeros(2, len(beamline.dofs), dtype=torch.float64, requires_grad=True)
    states, valid = fast(dofs)
    states[:, 0].sum().backward()
    assert valid.all() and dofs.grad is not None and dofs.grad.abs().sum() > 0


def test_bad_buckets_are_a_clear_error():
    beamline = committed("system1")
    with pytest.raises(ValueError, match="ascending"):
        CompiledStates(beamline, buckets=(16, 4))


def test_buckets_keep_each_call_within_64k_rays():
    beamline = committed("system1")
    assert CompiledStates(beamline, n_rays=1024, buckets=(1, 4, 16, 64)).buckets == (1, 4, 16, 64)
    assert CompiledStates(beamline, n_rays=4096, buckets=(1, 4, 16, 64)).buckets == (1, 4, 16)
    assert CompiledStates(beamline, n_rays=2**17, buckets=(4,)).buckets == (1,)


def test_a_chief_ray_readout_is_refused_by_calibration():
    # system1_levers.yaml (readout.centre chief_ray) compiles: the equality test above covers it
    from optics_twin.calibrate.model import CalibrationModel

    with pytest.raises(BeamlineError, match="readout.centre"):
        CalibrationModel(committed("system1_levers"))
