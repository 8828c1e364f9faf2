"""The sensor guard: a move that would walk the spot off the camera is shortened before the machine makes
it, on a machine whose readout differs from the guard's model, and a move well inside is left alone."""

import numpy as np
import pytest
import torch

from optics_twin.backends import RaytraceBackend
from optics_twin.beamline import Beamline
from optics_twin.camera_view import CameraView
from optics_twin.schema import ReadoutSpec
from rl.aligners import run_aligner
from rl.aligners.guard import SensorGuard
from rl.env import AlignmentTask
from tests.conftest import REPO, committed


class Push:
    """An aligner that proposes the same action every step (here: one that walks the spot outwards)."""

    name = "push"

    def __init__(self, action):
        self.action = np.asarray(action, float)

    def reset(self, task, dofs, states, targets):
        self.n = len(dofs)

    def propose(self, active):
        return np.repeat(self.action[None], self.n, axis=0)

    def observe(self, active, dofs, states, valid):
        pass


def shifted_machine(model: Beamline, dx: float) -> Beamline:
    """The model whose camera reports every centre ``dx`` mm further in x, with a sensor no spot leaves
    (so the test sees where the spot went, on or off the real sensor)."""
    detector = model.spec.detector.model_copy(update={"readout": ReadoutSpec(offset=(dx, 0.0, 0.0, 0.0))})
    return CameraView.unbounded(Beamline(model.spec.model_copy(update={"detector": detector}), model.path)).beamline


@pytest.fixture(scope="module")
def outward_runs():
    model = committed("system1")
    machine = AlignmentTask(RaytraceBackend(shifted_machine(model, 0.3)), max_steps=6)
    push = np.zeros(12)
    push[model.dof_names.index("m1.tilt_y")], push[model.dof_names.index("m2.tilt_y")] = 1.0, -1.0  # +2.7 mm in cx
    dofs = np.zeros((1, 12))
    states, _ = machine.measure(dofs)
    pairs = (dofs, states, states - [1.0, 0.0, 0.0, 0.0])  # a target the other way: the pusher never gets there
    guard = SensorGuard(Push(push), model, margin=0.05)
    guarded = run_aligner(guard, machine, pairs, 6, 1e-12)
    free = run_aligner(Push(push), machine, pairs, 6, 1e-12)
    return model, guard, guarded, free


def test_the_guard_keeps_the_machines_spot_inside_the_sensor_less_its_margin(outward_runs):
    model, guard, guarded, free = outward_runs
    half_width = model.detector.width / 2
    assert free.states[0, 1:, 0].max() > half_width + 0.1  # unguarded, the push walks the spot off the camera
    centres = guarded.states[0, :, 0]
    # the guard's model does not know the machine's 0.3 mm: only its correction from the measured spot can
    # keep the machine's centre inside (the model's own centre stays 0.3 mm short of the limit)
    assert centres.max() <= half_width - 0.05 + 1e-3
    assert centres.max() > half_width - 0.05 - 0.35  # ... and it got near the limit: halved, not frozen at once
    assert guard.vetoed >= 2


def test_on_a_camera_that_cuts_the_spot_at_its_edge_the_guard_still_stops_in_time():
    """The twin's own camera reads a spot on its edge with clipped moments (the centre it reports lies
    inside the sensor while the spot's does not): a correction taken from that reading against the
    unbounded model would pull every prediction back inside, and the beam would walk off."""
    model = committed("system1")
    n = model.dof_names.index
    camera = AlignmentTask(RaytraceBackend(model), max_steps=30)
    push, dofs = np.zeros(12), np.zeros((1, 12))
    push[n("m2.z")] = -0.02  # 0.02 mm a step in +cx
    dofs[0, n("m1.tilt_y")], dofs[0, n("m2.tilt_y")], dofs[0, n("m2.z")] = 0.4, -0.4, -0.425  # cut by the edge
    states, valid = camera.measure(dofs)
    start_centre = CameraView.unbounded(model).beyond(dofs)[0][0, 0]
    assert valid[0] and start_centre > states[0, 0] + 0.02  # the camera reads it 0.03 mm further in than it is
    pairs = (dofs, states, states - [1.0, 0.0, 0.0, 0.0])
    free = run_aligner(Push(push), camera, pairs, 30, 1e-12)
    guarded = run_aligner(SensorGuard(Push(push), model, margin=0.01), camera, pairs, 30, 1e-12)
    assert free.lost[0]  # unguarded, the spot walks off the camera
    assert not guarded.lost[0]
    assert CameraView.unbounded(model).beyond(guarded.dofs[0])[0][:, 0].max() <= start_centre + 1e-9  # no further out


def test_a_policy_held_at_the_edge_is_stuck_there_and_a_model_fallback_aligns_it():
    """A deterministic policy that the guard holds still proposes the same move again: it never gets
    anywhere. With a fallback the held rows take the model-based aligner's move, vetted alike."""
    from rl.aligners.model_based import ModelAligner

    model = committed("system1")
    n = model.dof_names.index
    camera = AlignmentTask(RaytraceBackend(model), max_steps=12)
    push, dofs = np.zeros(12), np.zeros((1, 12))
    push[n("m2.z")] = -0.02  # 0.02 mm a step in +cx: outwards
    dofs[0, n("m1.tilt_y")], dofs[0, n("m2.tilt_y")], dofs[0, n("m2.z")] = 0.4, -0.4, -0.425  # on the edge
    states, _ = camera.measure(dofs)
    targets, _ = camera.measure(np.zeros((1, 12)))  # the nominal spot, 2.5 mm further in
    pairs = (dofs, states, targets)
    held = SensorGuard(Push(push), model)
    stuck = run_aligner(held, camera, pairs, 12, 0.05)
    assert not stuck.success[0] and not stuck.lost[0]
    assert np.allclose(stuck.dofs[0], dofs[0])  # held still at every step
    rescued = SensorGuard(Push(push), model, fallback=ModelAligner(model))
    with torch.no_grad():  # as evaluations run: the fallback's model still has its gradients
        aligned = run_aligner(rescued, camera, pairs, 12, 0.05)
    assert aligned.success[0] and not aligned.lost[0]
    assert rescued.fallback_moves >= 1 and "falling back on" in rescued.name


def test_a_spot_beyond_the_limit_may_move_inwards():
    model = committed("system1")
    n = model.dof_names.index
    task = AlignmentTask(RaytraceBackend(model), max_steps=3)
    dofs = np.zeros((1, 12))
    dofs[0, n("m1.tilt_y")], dofs[0, n("m2.tilt_y")], dofs[0, n("m2.z")] = 0.4, -0.4, -0.425  # on the edge
    states, _ = task.measure(dofs)
    inwards = np.zeros(12)
    inwards[n("m2.z")] = 0.01  # 0.01 mm in -cx: still beyond the limit after the move, but further in
    guard = SensorGuard(Push(inwards), model)
    guard.reset(task, dofs, states, np.zeros((1, 4)))
    assert np.array_equal(guard.propose(np.array([True])), inwards[None])
    guard = SensorGuard(Push(-inwards), model)
    guard.reset(task, dofs, states, np.zeros((1, 4)))
    assert not guard.propose(np.array([True])).any()  # outwards: held still


def test_moves_well_inside_the_sensor_pass_unchanged():
    model = committed("system1")
    task = AlignmentTask(RaytraceBackend(model), max_steps=3)
    small = np.full(12, 0.05)
    guard = SensorGuard(Push(small), model)
    dofs = np.zeros((2, 12))
    states, _ = task.measure(dofs)
    guard.reset(task, dofs, states, states.copy())
    assert np.array_equal(guard.propose(np.array([True, True])), np.repeat(small[None], 2, axis=0))
    assert guard.vetoed == 0


@pytest.mark.parametrize("margin, halvings", [(-0.1, 3), (float("nan"), 3), (0.02, -1), (0.02, 1.5)])
def test_bad_guard_settings_are_refused(margin, halvings):
    with pytest.raises(ValueError, match="margin|halvings"):
        SensorGuard(Push(np.zeros(12)), committed("system1"), margin=margin, halvings=halvings)


def test_align_cli_guards_an_agent(capsys, monkeypatch):
    import json

    from rl.align import main

    monkeypatch.chdir(REPO)
    args = ["--method", "agent", "--agent", "checkpoints/agents/system1_paper_recipe_attention.pt", "--seed", "1"]
    code = main([*args, "--max-steps", "3", "--guard", "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code in (0, 1) and report["method"] == "agent attention + sensor guard" and not report["beam_lost"]
    code = main([*args, "--max-steps", "3", "--guard", "--guard-fallback", "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code in (0, 1) and "falling back on model" in report["method"] and not report["beam_lost"]
    assert main([*args, "--max-steps", "3", "--guard-fallback"]) == 2
    assert "--guard-fallback needs --guard" in capsys.readouterr().err


def test_align_runs_a_twin_trained_agent_on_another_machine_only_when_asked(capsys, monkeypatch):
    from rl.align import main

    monkeypatch.chdir(REPO)
    args = ["--method", "agent", "--agent", "checkpoints/agents/system1_agent_calibrated.pt"]
    assert main([*args, "--max-steps", "2"]) == 2  # trained on the calibrated twin, not on system1.yaml
    assert "the agent was made with" in capsys.readouterr().err
    assert main([*args, "--max-steps", "2", "--allow-other-beamline", "--guard"]) in (0, 1)
    assert "is not the beamline the agent was trained on" in capsys.readouterr().err
