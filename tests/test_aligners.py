"""Model-based alignment: the model's Jacobian is the finite difference, a damped least-squares step
lands on a linear problem's answer, and the aligner converges both on the twin it models and on a
machine that differs from its model."""

import numpy as np
import pytest
import torch

from optics_twin.calibrate.model import CalibrationModel
from rl.aligners import JacobianAligner, ModelAligner, model_jacobian, run_aligner
from rl.aligners.model_based import _damped_step
from rl.env import AlignmentTask
from rl.evaluate import evaluation_pairs
from tests.conftest import REPO, committed


def test_model_jacobian_is_the_finite_difference():
    beamline = committed("system1")
    dofs = np.random.default_rng(0).uniform(*beamline.dof_bounds, (4, 12)) * 0.3
    _, valid, jac = model_jacobian(beamline, dofs)
    assert valid.all()
    h = 1e-6
    for j in range(12):
        step = np.zeros(12)
        step[j] = h
        fd = (beamline.state(dofs + step)[0] - beamline.state(dofs - step)[0]) / (2 * h)
        assert np.allclose(jac[:, :, j], fd, atol=1e-5), beamline.dof_names[j]


def test_the_aligners_jacobian_near_the_edge_is_the_finite_difference_of_what_the_camera_reads():
    """Where the spot reaches the sensor's edge the aligner reads the real camera (the cut spot), else the
    unbounded model: its Jacobian is the derivative of that reading, row by row."""
    beamline = committed("system1")
    aligner = ModelAligner(beamline)
    dofs = np.random.default_rng(0).uniform(*beamline.dof_bounds, (60, 12))
    unbounded = aligner.view.beyond(dofs)[0]
    seen, seen_valid = beamline.state(dofs)
    cut = aligner._near_edge(unbounded) & seen_valid & (np.abs(seen - unbounded).max(1) > 1e-3)
    assert cut.sum() >= 3  # rows where the camera's reading differs from the unbounded spot
    rows = np.flatnonzero(cut)[:3].tolist() + [int(np.flatnonzero(~aligner._near_edge(unbounded))[0])]
    states, valid, jac = aligner._model_jacobian(dofs[rows])
    assert valid.all() and np.array_equal(states[:3], seen[rows[:3]])
    h = 1e-6
    for j in range(12):
        step = np.zeros(12)
        step[j] = h
        fd = (aligner._model_states(dofs[rows] + step)[0] - aligner._model_states(dofs[rows] - step)[0]) / (2 * h)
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
    beamline = committed("system1")
    changes = {"pose.m1.tilt_x": 1.0, "surface.m2.radius": 0.6, "motion.m2[x,x]": -0.5, "readout.scale.a": 1.0}
    return beamline, MachineBackend(beamline, changes)  # in units of each prior width (0.2 deg, 3 %, 0.1, 5 %)


def test_model_aligner_on_the_twin_it_models():
    beamline = committed("system1")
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


def test_a_perturbed_machine_is_one_fixed_draw_that_moves_the_spot():
    from optics_twin.randomize import PerturbedBackend, RandomizationSpec

    beamline = committed("system1")
    spec = RandomizationSpec.read(REPO / "beamlines" / "randomization.yaml")
    dofs = np.random.default_rng(2).uniform(-0.3, 0.3, (5, 12))
    first, again, other = (PerturbedBackend(beamline, spec, seed=s) for s in (3, 3, 4))
    assert np.array_equal(first.state(dofs)[0], again.state(dofs)[0])  # same seed, same machine and noise
    drawing = beamline.state(dofs)[0]
    assert 1e-3 < np.abs(first.state(dofs)[0] - drawing).max() < 0.5  # a few hundredths of a mm: calibration's
    assert not np.allclose(first.state(dofs)[0], other.state(dofs)[0])
    assert np.array_equal(first.configuration, again.configuration)  # one machine for all readings


def test_targets_on_the_sensors_edge_are_reached_without_losing_the_beam():
    """A spot half off the camera reads as the camera reads it (clipped moments): a model that traced an
    unbounded sensor there mistook the clipping for a model error and walked the beam off (pairs 28 and
    56 of seed 0 did, before)."""
    beamline = committed("system1")
    task = AlignmentTask(__import__("optics_twin.backends", fromlist=["x"]).RaytraceBackend(beamline), max_steps=10)
    pairs = evaluation_pairs(task, 200, seed=0)
    edge = [28, 56]
    pairs = tuple(np.asarray(p)[edge] for p in pairs)
    half_height = beamline.detector.height / 2
    assert (np.abs(pairs[2][:, 1]) + pairs[2][:, 3] > half_height - 0.1).all()  # the targets touch the edge
    result = run_aligner(ModelAligner(beamline), task, pairs, 10, 0.05)
    assert result.success.all() and not result.lost.any()


def test_the_trust_region_halves_after_a_bad_move_and_grows_back_after_good_ones():
    beamline = committed("system1")
    task = AlignmentTask(__import__("optics_twin.backends", fromlist=["x"]).RaytraceBackend(beamline), max_steps=10)
    dofs, states, targets = evaluation_pairs(task, 2, seed=5)
    aligner = ModelAligner(beamline)
    aligner.reset(task, dofs, states, targets)
    aligner.propose(np.ones(2, bool))
    promised = aligner.predicted.copy()
    worse = targets + 1.0  # episode 0 measured far worse than before
    measured = np.stack([worse[0], promised[1]])  # episode 1 exactly as promised
    aligner._update_trust(np.arange(2), measured, np.ones(2, bool))
    assert aligner.radius[0] == 0.5 and aligner.radius[1] == 1.0
    assert aligner.model_error[1] < 1e-12 and aligner.model_error[0] > 0.5
    aligner._update_trust(np.arange(2), measured, np.ones(2, bool))  # nothing proposed since: nothing judged
    assert aligner.radius[0] == 0.5
    aligner.propose(np.ones(2, bool))
    aligner._update_trust(np.arange(2), worse, np.ones(2, bool))
    assert aligner.radius[0] == 0.25 and aligner.radius[1] == 0.5  # worse again, both
    aligner.propose(np.ones(2, bool))
    aligner._update_trust(np.arange(2), aligner.predicted.copy(), np.ones(2, bool))
    assert list(aligner.radius) == [0.5, 1.0]  # a move that did what was promised doubles it (to one step at most)
