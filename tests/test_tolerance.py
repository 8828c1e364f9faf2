"""Per-quantity tolerances: a spot 90 um off in cx passes the paper's WMAE <= 0.05 mm and fails a
tolerance of 5 um on the centre; the text form, relative bounds and the messages naming what is out."""

import numpy as np
import pytest

from optics_twin.backends import RaytraceBackend
from optics_twin.errors import UsageError
from rl.aligners import run_aligner
from rl.env import AlignmentTask
from rl.tolerance import Tolerance
from tests.conftest import KB, committed


def test_the_text_form_and_relative_bounds():
    t = Tolerance.parse("centre=0.005, a=10%,b=0.001")
    assert t.value == (0.005, 0.005, 0.1, 0.001) and t.relative == (False, False, True, False)
    target = np.array([[0.0, 0.0, 0.006, 0.002]])
    assert np.allclose(t.limits(target), [[0.005, 0.005, 0.0006, 0.001]])
    assert Tolerance.parse("size=50%").limits(target)[0, 2:].tolist() == [0.003, 0.001]
    assert np.isinf(Tolerance.parse("cx=1").value[1])  # not named, not judged
    for bad in ("", "cx", "q=1", "cx=-1", "cx=abc", "cx=nan"):
        with pytest.raises(UsageError):
            Tolerance.parse(bad)


class Still:
    """An aligner that never moves."""

    name = "still"

    def reset(self, task, dofs, states, targets):
        self.d = dofs.shape[1]

    def propose(self, active):
        return np.zeros((len(active), self.d))

    def observe(self, active, dofs, states, valid):
        pass


def test_a_spot_90_um_off_is_aligned_by_epsilon_and_not_by_a_tolerance():
    beamline = committed("kb_synchrotron")
    state, _ = beamline.state(np.zeros((1, len(beamline.dofs))))
    target = state.copy()
    target[0, 0] += 0.09  # cx 90 um off; WMAE = 0.045 mm <= 0.05
    pairs = (np.zeros((1, len(beamline.dofs))), state, target)
    plain = AlignmentTask(RaytraceBackend(beamline))
    assert run_aligner(Still(), plain, pairs, max_steps=1, epsilon=0.05).success[0]
    strict = AlignmentTask(RaytraceBackend(beamline), tolerance=Tolerance.parse("centre=0.005,size=20%"))
    assert not run_aligner(Still(), strict, pairs, max_steps=1, epsilon=0.05).success[0]
    assert not strict.success(state, target, np.zeros(1, bool))[0]
    assert "cx off by 0.09 mm (allowed 0.005)" in strict.tolerance.misses(state[0], target[0])


def test_the_align_command_says_which_quantity_is_out(capsys):
    from rl.align import main

    args = [
        "--beamline",
        str(KB),
        "--method",
        "lm-broyden",
        "--max-steps",
        "1",
        "--seed",
        "3",
        "--tolerance",
        "cx=1e-7",
    ]
    assert main(args) == 1
    out = capsys.readouterr().out
    assert "not aligned" in out and "cx off by" in out and "allowed 1e-07" in out


def test_the_plan_refuses_to_call_a_spot_outside_tolerance_aligned():
    from bluesky import RunEngine

    from optics_twin.devices import SimulatedBeamline
    from rl.plans import align

    sim = SimulatedBeamline.from_yaml(KB, exact=True)
    state, _ = sim.beamline.state(np.zeros((1, len(sim.beamline.dofs))))
    target = state[0].copy()
    target[0] += 0.09
    engine = RunEngine({}, call_returns_result=True)
    plain = engine(align(Still(), sim.motors, sim.camera, target, epsilon=0.05, max_steps=1)).plan_result
    assert plain["success"]
    strict = engine(
        align(Still(), sim.motors, sim.camera, target, 0.05, 1, tolerance=Tolerance.parse("centre=0.005"))
    ).plan_result
    assert not strict["success"] and "cx off by" in strict["message"]


def test_the_environment_takes_a_tolerance():
    from rl.env import BeamlineAlign

    env = BeamlineAlign(str(KB), tolerance="centre=0.005")
    assert env.task.tolerance == Tolerance.parse("cx=0.005,cy=0.005")
    state = np.array([[0.0, 0.0, 0.005, 0.002]])
    off = state + [0.09, 0.0, 0.0, 0.0]
    assert not env.task.success(off, state, np.zeros(1, bool))[0]
    assert env.task.success(state, state, np.zeros(1, bool))[0]


def test_an_unreachable_target_is_named_and_the_aligner_stops_on_its_plateau(capsys):
    """A focus smaller than the source's image: the model-based aligner says so, with the nearest spot the
    optics make, and stops instead of spending its budget (issue 38: it moved for 6 steps on a plateau)."""
    from rl.align import main

    args = ["--beamline", str(KB), "--method", "gradient", "--target", "0,0,0.0005,0.0005", "--epsilon", "0.001"]
    assert main([*args, "--max-steps", "10", "--json"]) == 1
    import json

    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert report["unreachable"] and len(report["steps"]) <= 6  # stopped on its plateau, not after ten moves
    closest = np.array(report["closest"])
    assert closest[2] > 0.004 and closest[3] > 0.001  # the optics' smallest spot: ~5.4 x 1.6 um


def test_a_reachable_target_is_not_given_up():
    from rl.aligners import ModelAligner
    from rl.evaluate import evaluation_pairs

    beamline = committed("kb_synchrotron")
    task = AlignmentTask(RaytraceBackend(beamline))
    pairs = evaluation_pairs(task, 8, seed=1)
    aligner = ModelAligner(beamline)
    result = run_aligner(aligner, task, pairs, max_steps=5, epsilon=0.001)
    assert result.success.all() and not aligner.gave_up.any()
