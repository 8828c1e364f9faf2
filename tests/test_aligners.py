"""Model-based alignment: the model's Jacobian is the finite difference, a damped least-squares step
lands on a linear problem's answer, and the aligner converges both on the twin it models and on a
machine that differs from its model."""

import numpy as np
import pytest
import torch

import optics_twin
from optics_twin.calibrate.model import CalibrationModel
from rl.aligners import JacobianAligner, ModelAligner, model_jacobian, run_aligner
from rl.aligners.model_based import _damped_step
from rl.env import AlignmentTask
from rl.evaluate import evaluation_pairs
from tests.conftest import REPO

SYSTEM1 = REPO / "beamlines" / "system1.yaml"


def test_model_jacobian_is_the_finite_difference():
    beamline = optics_twin.load(SYSTEM1)
    dofs = np.random.default_rng(0).uniform(*beamline.dof_bounds, (4, 12)) * 0.3
    _, valid, jac = model_jacobian(beamline, dofs)
    assert valid.all()
    h = 1e-6
    for j in range(12):
        step = np.zeros(12)
        step[j] = h
        fd = (beamline.state(dofs + step)[0] - beamline.state(dofs - step)[0]) / (2 * h)
        assert np.allclose(jac[:, :, j], fd, atol=1e-5), beamline.dof_names[j]


def test_a_damped_step_lands_on_a_linear_problems_answer():
    rng = np.random.default_rng(1)
    jac = rng.normal(size=(3, 4, 12))
    residual = rng.normal(size=(3, 4))
    step = _damped_step(jac, residual, np.ones(12), damping=1e-12)
    assert np.allclose(np.einsum("bcd,bd->bc", jac, step), -residual, atol=1e-8)  # J d = -r exactly
    # and it is the shortest such step (the damping picks, of all the answers, the one nearest)
    nullspace_move = np.linalg.svd(jac[0])[2][-1]
    assert np.linalg.norm(step[0]) < np.linalg.norm(step[0] + 0.1 * nullspace_move)


class MachineBackend:
    """A machine that is not the model: the twin with known errors (numbers of the calibration model)."""

    name = "perturbed"

    def __init__(self, beamline, changes):
        self.beamline = beamline
        self.model = CalibrationModel(beamline, n_rays=beamline.n_rays)
        self.theta = torch.zeros(self.model.size, dtype=torch.float64)
        for name, value in changes.items():
            self.theta[self.model.names.index(name)] = value

    def state(self, dofs):
        with torch.no_grad():
            states, valid = self.model.states(self.theta, torch.as_tensor(np.asarray(dofs, float)))
        return states.numpy(), valid.numpy()


@pytest.fixture(scope="module")
def machine():
    beamline = optics_twin.load(SYSTEM1)
    changes = {"pose.m1.tilt_x": 1.0, "surface.m2.radius": 0.6, "motion.m2[x,x]": -0.5, "readout.scale.a": 1.0}
    return beamline, MachineBackend(beamline, changes)  # in units of each prior width (0.2 deg, 3 %, 0.1, 5 %)


def test_model_aligner_on_the_twin_it_models():
    beamline = optics_twin.load(SYSTEM1)
    task = AlignmentTask(__import__("optics_twin.backends", fromlist=["x"]).RaytraceBackend(beamline), max_steps=10)
    pairs = evaluation_pairs(task, 24, seed=11)
    result = run_aligner(ModelAligner(beamline), task, pairs, 10, 0.05)
    assert result.coverage >= 0.95 and result.avg_k <= 2.5 and not result.lost.any()


def test_model_aligner_converges_on_a_machine_that_is_not_its_model(machine):
    beamline, backend = machine
    task = AlignmentTask(backend, max_steps=10)
    pairs = evaluation_pairs(task, 24, seed=12)
    drawing_error = np.abs(backend.state(pairs[0])[0] - beamline.state(pairs[0])[0]).max()
    assert drawing_error > 0.1  # the model is really wrong about this machine
    model = run_aligner(ModelAligner(beamline), task, pairs, 10, 0.05)
    probe = run_aligner(JacobianAligner(beamline), task, pairs, 10, 0.05)
    assert model.coverage >= 0.9 and not model.lost.any()
    assert model.coverage >= probe.coverage
