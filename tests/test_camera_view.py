"""The camera view: one trace read through the real camera and a wider one, numpy or torch alike."""

import numpy as np
import pytest
import torch

from optics_twin.camera_view import UNBOUNDED_MM, CameraView
from tests.conftest import committed


@pytest.fixture(scope="module")
def walk():
    real = committed("system1")
    tilt = np.zeros((40, 12))
    tilt[:, real.dof_names.index("m1.tilt_x")] = np.linspace(0.0, 0.6, 40)  # deg: the spot walks off the sensor
    return real, tilt


def test_the_camera_side_is_the_file_and_the_unbounded_side_sees_every_spot(walk):
    real, tilt = walk
    view = CameraView.unbounded(real)
    assert min(view.beamline.detector.width, view.beamline.detector.height) == pytest.approx(UNBOUNDED_MM)
    reading = view.read(tilt)
    seen, on_sensor = real.state(tilt)
    np.testing.assert_array_equal(reading.seen, seen)  # the real camera's reading of the same rays
    np.testing.assert_array_equal(reading.on_sensor, on_sensor)
    assert reading.arrived.all() and not on_sensor.all()
    states, valid = reading.past_the_edge()
    assert valid.all()
    np.testing.assert_array_equal(states[on_sensor], seen[on_sensor])
    np.testing.assert_array_equal(states[~on_sensor], reading.wide[~on_sensor])
    # the spot's true centre keeps walking (1 deg of tilt deflects by 2 deg: far past the 10 mm sensor)
    assert np.all(np.diff(reading.wide[:, 1]) != 0) and np.abs(reading.wide[-1, :2]).max() > real.detector.height


def test_torch_in_torch_out_with_gradients(walk):
    real, tilt = walk
    view = CameraView.wider(real, 3.0)
    q = torch.as_tensor(tilt).requires_grad_(True)
    states, valid = view.read(q).past_the_edge()
    assert isinstance(states, torch.Tensor) and valid.dtype == torch.bool
    np.testing.assert_allclose(states.detach().numpy(), view.read(tilt).past_the_edge()[0], rtol=0, atol=1e-12)
    (grad,) = torch.autograd.grad(states[:, 1].sum(), q)
    assert torch.isfinite(grad).all() and grad[valid, real.dof_names.index("m1.tilt_x")].abs().min() > 0


def test_a_camera_larger_than_the_trace_is_refused(walk):
    real, _ = walk
    with pytest.raises(ValueError, match="within its detector"):
        CameraView(real, (real.detector.width * 2, real.detector.height))
