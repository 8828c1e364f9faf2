"""The twin as Bluesky devices: the camera's spot fit against known moments and against the ray-hit state,
and the alignment plan in a RunEngine (documents, soft limits and travel cap, beam-lost recovery, and
the same episodes as rl.evaluate). No network, no EPICS."""

import json

import numpy as np
import pytest
from bluesky import RunEngine

from optics_twin.camera import CameraModel, Grid, fit_spot, render
from optics_twin.devices import SimulatedBeamline
from rl.env import AlignmentTask
from rl.plans import align
from tests.conftest import REPO, SYSTEM1, committed

AGENT = REPO / "checkpoints" / "agents" / "system1_paper_recipe_attention.pt"


def gaussian_image(grid, cx, cy, sx, sy, total=2e6, background=100.0, noise=0.0, rng=None):
    x, y = grid.centres()
    px, py = grid.pitch
    g = np.exp(-0.5 * ((x[None] - cx) / sx) ** 2 - 0.5 * ((y[:, None] - cy) / sy) ** 2)
    image = total * g / g.sum() + background
    if noise:
        image = image + (rng or np.random.default_rng(0)).normal(0, noise, image.shape)
    return image


@pytest.mark.parametrize("cx, cy, sx, sy", [(0.0, 0.0, 0.06, 0.05), (1.2, -0.8, 0.1, 0.03), (-2.0, 1.5, 0.04, 0.08)])
def test_spot_fit_recovers_known_moments(cx, cy, sx, sy):
    grid = Grid(5.12, 4.096, 1280, 1024)
    fit = fit_spot(gaussian_image(grid, cx, cy, sx, sy), grid, min_signal=1e4)
    assert fit.beam and not fit.clipped
    assert fit.state == pytest.approx([cx, cy, 2 * sx, 2 * sy], rel=1e-3, abs=1e-6)
    # with read noise (5 counts a pixel against a peak of ~1000) the widths scatter by ~1 %, unbiased
    noisy = np.array(
        [
            fit_spot(gaussian_image(grid, cx, cy, sx, sy, noise=5.0, rng=np.random.default_rng(s)), grid, 1e4).state
            for s in range(6)
        ]
    )
    assert np.abs(noisy[:, :2] - [cx, cy]).max() < 2e-4
    assert np.abs(noisy[:, 2:] / [2 * sx, 2 * sy] - 1).max() < 0.03
    assert np.abs(noisy[:, 2:].mean(0) / [2 * sx, 2 * sy] - 1).max() < 0.01


def test_no_light_is_no_beam_and_an_edge_spot_is_flagged():
    grid = Grid(5.12, 4.096, 1280, 1024)
    dark = np.full((1024, 1280), 100.0) + np.random.default_rng(1).normal(0, 5, (1024, 1280))
    assert not fit_spot(dark, grid, min_signal=1e4).beam
    edge = fit_spot(gaussian_image(grid, 2.52, 0.0, 0.06, 0.05), grid, min_signal=1e4)
    assert edge.beam and edge.clipped


def test_camera_image_agrees_with_the_ray_hit_state_at_the_default_noise():
    beamline = committed("system1")
    grid = Grid(beamline.detector.width, beamline.detector.height, *beamline.spec.detector.pixels)
    dofs = np.random.default_rng(2).uniform(*beamline.dof_bounds, (12, 12)) * 0.5
    rng = np.random.default_rng(3)
    checked = 0
    for d in dofs:
        spot = beamline.spot(d[None])
        if not bool(spot.stats.valid[0]):
            continue
        arrived = spot.result.arrived[0].numpy()
        image = render(
            spot.result.u[0].numpy()[arrived],
            spot.result.v[0].numpy()[arrived],
            grid,
            CameraModel.default(),
            rng,
            launched=spot.launched,
        )
        fit = fit_spot(image, grid, min_signal=0.05 * CameraModel.default().full_signal())
        assert fit.beam
        assert np.abs(fit.state - spot.stats.state[0].numpy()).max() < 2e-3  # 2 um: the stated tolerance
        checked += 1
    assert checked >= 6


def record(engine):
    documents = []
    engine.subscribe(lambda name, doc: documents.append((name, doc)))
    return documents


class Pushy:
    """An aligner that always asks for the largest moves, in one direction: limits must stop it."""

    name = "pushy"

    def __init__(self, sign=1.0):
        self.sign = sign

    def reset(self, task, dofs, states, targets):
        self.n = dofs.shape[1]

    def propose(self, active):
        return np.full((1, self.n), 5.0 * self.sign)  # beyond [-1, 1]: the plan caps it

    def observe(self, *args):
        pass


def test_plan_records_every_step_and_honours_limits_and_travel_cap():
    sim = SimulatedBeamline.from_yaml(SYSTEM1, camera=CameraModel.ideal())
    engine = RunEngine({}, call_returns_result=True)
    documents = record(engine)
    before = {n: m.position for n, m in sim.motors.items()}
    result = engine(align(Pushy(), sim.motors, sim.camera, [1.0, 1.0, 0.12, 0.1], 0.05, 3, travel_cap=0.1)).plan_result
    start = next(d for n, d in documents if n == "start")
    assert start["plan_name"] == "align" and start["aligner"] == "pushy" and start["epsilon"] == 0.05
    events = [d["data"] for n, d in documents if n == "event"]
    assert {"camera_cx", "camera_b", "camera_beam", "m1_x", "aligner_wmae", "aligner_step", "aligner_target"} <= set(
        events[0]
    )
    for _, doc in documents:  # every document is JSON (numpy arrays in the aligner's fields were not)
        json.dumps(doc)
    descriptor = next(d for n, d in documents if n == "descriptor")
    assert descriptor["hints"]["m1_x"] == {"fields": ["m1_x"]}  # the live table shows the motors
    steps = sim.beamline.dof_steps
    for motor in sim.motors.values():
        low, high = motor.limits
        assert low - 1e-12 <= motor.position <= high + 1e-12
    moved = np.array([sim.motors[n].position - before[n] for n in sim.motors])
    assert (np.abs(moved) <= 3 * 0.1 * steps + 1e-12).all()  # three steps of at most a tenth of a step
    assert result["steps"] >= 1


class SmallThenLarge:
    """A small move (the beam stays on the camera), then the largest of every motor (the beam leaves it)."""

    name = "small then large"

    def reset(self, task, dofs, states, targets):
        self.n, self.k = dofs.shape[1], 0

    def propose(self, active):
        self.k += 1
        action = np.full((1, self.n), 5.0)  # beyond [-1, 1]: the plan caps it, as Pushy's
        if self.k == 1:
            action[:] = 0.0
            action[0, 0] = 0.05  # m1.x: 0.05 mm
        return action

    def observe(self, *args):
        pass


def test_a_lost_beam_returns_to_the_last_position_where_it_was_seen():
    """Not to the start: the plan's motors end where the camera last saw the beam (after the small move)."""
    sim = SimulatedBeamline.from_yaml(SYSTEM1, camera=CameraModel.ideal())
    engine = RunEngine({}, call_returns_result=True)
    result = engine(align(SmallThenLarge(), sim.motors, sim.camera, [1.0, 1.0, 0.12, 0.1], 0.05, 10)).plan_result
    assert "beam lost at step 2" in result["message"]
    names = sim.beamline.dof_names
    positions = np.array([sim.motors[n].position for n in names])
    seen = np.zeros(len(names))
    seen[0] = 0.05 * sim.beamline.dof_steps[0]  # where step 1 left the optics
    assert np.allclose(positions, seen, atol=1e-12)
    sim.camera.trigger()
    assert sim.camera.state()[1]  # and the camera sees the beam there


def test_the_plan_reproduces_rl_evaluate_episode_for_episode():
    from rl.aligners import PolicyAligner
    from rl.aligners.policy import PolicyView
    from rl.checkpoints import load_agent
    from rl.evaluate import evaluation_pairs, run_episodes

    beamline = committed("system1")
    agent, saved = load_agent(AGENT)
    task = AlignmentTask(__import__("optics_twin.backends", fromlist=["x"]).RaytraceBackend(beamline), max_steps=10)
    pairs = evaluation_pairs(task, 12, seed=5)
    expected = run_episodes(agent, task, pairs, 10, 0.05, PolicyView.of(saved["config"]))
    sim = SimulatedBeamline(beamline, exact=True)
    engine = RunEngine({}, call_returns_result=True)
    for i in range(12):
        sim.move_to(pairs[0][i])
        aligner = PolicyAligner(agent, PolicyView.of(saved["config"]))
        result = engine(align(aligner, sim.motors, sim.camera, pairs[2][i], 0.05, 10)).plan_result
        assert result["success"] == bool(expected.success[i]), i
        if result["success"]:
            assert result["steps"] == int(expected.steps[i]), i


def test_a_noisy_camera_still_finds_the_spot():
    """At 3x the default noise the 4-sigma noise spikes scattered over the megapixel sensor must not be
    taken for spot (they dragged the first moments off until the fit declared 'no beam')."""
    beamline = committed("system1")
    grid = Grid(beamline.detector.width, beamline.detector.height, *beamline.spec.detector.pixels)
    spot = beamline.spot()
    arrived = spot.result.arrived[0].numpy()
    camera = CameraModel.default().scaled(3.0)
    truth = spot.stats.state[0].numpy()
    for seed in range(3):
        image = render(
            spot.result.u[0].numpy()[arrived],
            spot.result.v[0].numpy()[arrived],
            grid,
            camera,
            np.random.default_rng(seed),
            launched=spot.launched,
        )
        fit = fit_spot(image, grid, min_signal=0.05 * camera.full_signal())
        assert fit.beam
        assert np.abs(fit.state - truth).max() < 0.05  # mm: within the tighter success threshold


class Small(Pushy):
    """Small moves that keep the beam on the camera."""

    def propose(self, active):
        return np.full((1, self.n), 0.05 * self.sign)


def test_a_motor_that_fails_mid_plan_leaves_every_motor_at_the_last_measured_position():
    sim = SimulatedBeamline.from_yaml(SYSTEM1, camera=CameraModel.ideal())
    broken, calls = sim.motors["m2.tilt_x"], {"n": 0}
    real_set = broken.set

    def set_then_fail(position, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:  # the second step's move
            raise RuntimeError("controller fault")
        return real_set(position, **kwargs)

    broken.set = set_then_fail
    engine = RunEngine({})
    documents = record(engine)
    with pytest.raises(RuntimeError, match="controller fault"):
        engine(align(Small(), sim.motors, sim.camera, [1.0, 1.0, 0.12, 0.1], 0.001, 5))
    measured = [d["data"] for n, d in documents if n == "event"][-1]  # the last reading the plan recorded
    for name, motor in sim.motors.items():
        assert motor.position == pytest.approx(measured[motor.name], abs=1e-9), name
    stop = next(d for n, d in documents if n == "stop")
    assert stop["exit_status"] == "fail" and "controller fault" in stop["reason"]


class Adversarial(Pushy):
    def propose(self, active):
        return np.full((1, self.n), np.nan)


def test_a_nan_action_stops_the_plan_where_it_was_measured():
    sim = SimulatedBeamline.from_yaml(SYSTEM1, camera=CameraModel.ideal())
    before = {n: m.position for n, m in sim.motors.items()}
    result = RunEngine({}, call_returns_result=True)(
        align(Adversarial(), sim.motors, sim.camera, [1.0, 1.0, 0.12, 0.1], 0.05, 3)
    ).plan_result
    assert not result["success"] and "no finite move" in result["message"]
    assert {n: m.position for n, m in sim.motors.items()} == before


def test_a_saturated_camera_is_never_called_aligned():
    import dataclasses

    bright = dataclasses.replace(CameraModel.default(), exposure_ms=2000.0)  # 200 x the default light
    sim = SimulatedBeamline.from_yaml(SYSTEM1, camera=bright, seed=0)
    sim.camera.trigger()
    state, _ = sim.camera.state()
    assert sim.camera.saturated.get() == 1
    # even a target equal to the (saturated) reading itself, which a trusting plan would call aligned at once
    result = RunEngine({}, call_returns_result=True)(align(Small(), sim.motors, sim.camera, state, 0.05, 3)).plan_result
    assert not result["success"] and "saturated" in result["message"]
