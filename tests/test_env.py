"""The alignment environment's contract: checkers, spaces, seeding, reward, termination, truncation,
beam lost, clipping, pickling, vectorisation, and both backends through the same env code."""

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import optics_twin  # registers the environment id
from rl.env import BeamlineAlign, BeamlineAlignVector, wmae
from tests.conftest import REPO, SYSTEM1, committed


@pytest.fixture(scope="module")
def env():
    return BeamlineAlign(beamline=str(SYSTEM1))


def test_gymnasium_and_sb3_checkers_pass_without_warnings():
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make("optics_twin/BeamlineAlign-v0", beamline=str(SYSTEM1)).unwrapped)
        sb3_checker.check_env(BeamlineAlign(beamline=str(SYSTEM1)), warn=True)


def test_registered_id_makes_the_env():
    made = gym.make("optics_twin/BeamlineAlign-v0", beamline=str(SYSTEM1), backend="raytrace")
    assert isinstance(made.unwrapped, BeamlineAlign)
    with pytest.raises(RuntimeError, match="reset"):  # no OrderEnforcing wrapper: the env checks itself
        gym.make("optics_twin/BeamlineAlign-v0", beamline=str(SYSTEM1)).step(np.zeros(12, np.float32))


@pytest.mark.slow
def test_gym_make_without_an_import_passes_sb3s_check_env():
    """In a fresh interpreter (nothing imported): gymnasium imports optics_twin from the id's module part, and
    the made env is one SB3's check_env accepts (it calls compute_reward on what it is given)."""
    import subprocess
    import sys

    code = (
        "import warnings, gymnasium as gym\n"
        "from stable_baselines3.common.env_checker import check_env\n"
        f"env = gym.make('optics_twin:optics_twin/BeamlineAlign-v0', beamline={str(SYSTEM1)!r})\n"
        "warnings.simplefilter('error')\n"
        "check_env(env, warn=True)\n"
        "print(type(env).__name__)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=REPO)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip().splitlines()[-1] == "BeamlineAlign"  # (SB3 first prints that it found a GoalEnv)


def test_spaces_are_float32_finite_and_sized_by_the_beamline(env):
    obs_space = env.observation_space
    for key in ("observation", "achieved_goal", "desired_goal"):
        assert obs_space[key].dtype == np.float32 and np.isfinite(obs_space[key].low).all()
        assert np.isfinite(obs_space[key].high).all()
    assert obs_space["observation"].shape == (4 + 12,)
    assert np.allclose(obs_space["achieved_goal"].high, [2.56, 2.048, 5.12, 4.096])
    assert env.action_space.shape == (12,) and env.action_space.dtype == np.float32


def rollout(env, seed, steps=5):
    obs, _ = env.reset(seed=seed)
    trace = [obs["observation"].copy(), obs["desired_goal"].copy()]
    rng = np.random.default_rng(99)
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 12).astype(np.float32))
        trace += [obs["observation"].copy(), np.float32(reward)]
        if terminated or truncated:
            break
    return trace


def test_same_seed_same_episode_different_seed_different(env):
    a, b, c = rollout(env, 3), rollout(env, 3), rollout(env, 4)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[1], c[1])


def test_reward_is_minus_wmae_of_the_papers_formula(env):
    achieved = np.array([[1.0, -0.5, 0.12, 0.10], [0.0, 0.0, 0.1, 0.1]])
    desired = np.array([[0.8, -0.1, 0.10, 0.13], [0.0, 0.0, 0.1, 0.1]])
    # WMAE = (|0.2| + |0.4|) / 2 + 2 * (|0.02| + |0.03|) / 2 = 0.3 + 0.05
    expected = -np.array([0.35, 0.0])
    assert np.allclose(env.compute_reward(achieved, desired, None), expected, atol=1e-6)
    assert np.allclose(wmae(achieved, desired), -expected)
    infos = [{"beam_lost": True}, {"beam_lost": False}]  # as HER buffers pass them
    rewards = env.compute_reward(achieved, desired, infos)
    assert rewards[0] == pytest.approx(env.task.lost_penalty) and rewards[1] == pytest.approx(0.0)
    assert env.compute_terminated(achieved, desired, infos).tolist() == [True, True]


def test_reaching_the_threshold_terminates_with_success(env):
    start = np.zeros(12)
    env.reset(seed=0, options={"initial_dofs": start, "target_dofs": start})
    _, reward, terminated, truncated, info = env.step(np.zeros(12, np.float32))
    assert terminated and not truncated and info["is_success"] and reward == pytest.approx(0.0, abs=1e-9)


def test_truncation_at_max_steps():
    env = BeamlineAlign(beamline=str(SYSTEM1), max_steps=3)
    low, _ = env.beamline.dof_bounds
    env.reset(seed=0, options={"initial_dofs": np.zeros(12), "target_dofs": 0.5 * low})
    flags = [env.step(np.zeros(12, np.float32))[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]


def test_losing_the_beam_ends_the_episode_with_the_penalty(env):
    index = env.dof_names.index("m1.tilt_x")
    start = np.zeros(12)
    env.reset(seed=0, options={"initial_dofs": start})
    push = np.zeros(12, np.float32)
    push[index] = 1.0
    for _ in range(4):  # 0.5 deg per step; the spot leaves the 4 mm sensor near 0.3 deg
        obs, reward, terminated, truncated, info = env.step(push)
        if terminated:
            break
    assert terminated and info["beam_lost"] and not info["is_success"]
    assert reward == pytest.approx(env.task.lost_penalty) and np.isfinite(reward)
    assert np.array_equal(obs["achieved_goal"], np.zeros(4, np.float32))


def test_moves_are_clipped_to_the_ranges_and_reported(env):
    _, high = env.beamline.dof_bounds
    start = np.zeros(12)
    start[0] = high[0]
    env.reset(seed=0, options={"initial_dofs": start})
    action = np.zeros(12, np.float32)
    action[0], action[1] = 1.0, 1.0
    _, _, _, _, info = env.step(action)
    assert info["clipped"][0] and not info["clipped"][1]
    assert info["dofs"][0] == pytest.approx(high[0])
    assert info["dofs"][1] == pytest.approx(env.beamline.dof_steps[1])


def test_travel_widens_the_motors_limits_about_the_centres_not_the_starts():
    """travel 3: a DOF at its range's top moves one step further and stops at centre + 3 half-widths; the
    observation's positions reach +-3 inside the observation space; starts are still drawn in the ranges."""
    wide = BeamlineAlign(beamline=str(SYSTEM1), travel=3.0)
    low, high = wide.beamline.dof_bounds
    centre, half = (low + high) / 2, (high - low) / 2
    start = centre.copy()
    start[0] = high[0]
    wide.reset(seed=0, options={"initial_dofs": start})
    action = np.zeros(12, np.float32)
    action[0] = 1.0
    _, _, _, _, info = wide.step(action)
    assert not info["clipped"][0] and info["dofs"][0] == pytest.approx(high[0] + wide.beamline.dof_steps[0])
    for _ in range(3):
        obs, _, _, _, info = wide.step(action)
    assert not info["beam_lost"] and info["clipped"][0]  # m1.x at +3 mm still hits system1's sensor
    assert info["dofs"][0] == pytest.approx(centre[0] + 3 * half[0])
    assert obs["observation"][4] == pytest.approx(3.0) and wide.observation_space.contains(obs)
    rng = np.random.default_rng(1)
    dofs, _ = wide.task.draw_valid(rng, 200)
    assert ((dofs >= low) & (dofs <= high)).all()
    with pytest.raises(ValueError, match="travel must be >= 1"):
        BeamlineAlign(beamline=str(SYSTEM1), travel=0.5)


def test_env_pickles_and_continues_identically(env):
    env.reset(seed=5)
    copy = pickle.loads(pickle.dumps(env))
    action = np.full(12, 0.3, np.float32)
    a, b = env.step(action), copy.step(action)
    assert np.array_equal(a[0]["observation"], b[0]["observation"]) and a[1] == b[1]


class CountingBackend:
    """Wraps a backend and counts its calls and the configurations per call."""

    def __init__(self, inner):
        self.inner, self.name, self.beamline, self.calls = inner, inner.name, inner.beamline, []

    def state(self, dofs):
        self.calls.append(len(dofs))
        return self.inner.state(dofs)


def test_batched_vector_env_steps_all_envs_in_one_backend_call():
    vec = gym.make_vec("optics_twin/BeamlineAlign-v0", num_envs=8, beamline=str(SYSTEM1))
    assert isinstance(vec, BeamlineAlignVector)
    counting = CountingBackend(vec.task.backend)
    vec.task.backend = counting
    vec.reset(seed=0)
    counting.calls.clear()
    obs, rewards, terminated, truncated, info = vec.step(vec.action_space.sample())
    assert counting.calls == [8]
    assert obs["observation"].shape == (8, 16) and rewards.shape == (8,) and info["wmae"].shape == (8,)


def test_vector_env_autoresets_on_the_next_step():
    vec = BeamlineAlignVector(num_envs=2, beamline=str(SYSTEM1), max_steps=2)
    vec.reset(seed=1)
    zero = np.zeros((2, 12), np.float32)
    vec.step(zero)
    _, _, terminated, truncated, _ = vec.step(zero)
    assert truncated.all() and not terminated.any()
    obs, rewards, terminated, truncated, info = vec.step(zero)  # the reset step
    assert (rewards == 0).all() and not terminated.any() and not truncated.any() and (info["step"] == 0).all()


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_sync_and_async_vectorisation_work(mode):
    # async workers are spawned: forking a process whose torch thread pool is running can deadlock
    kwargs = {"vector_kwargs": {"context": "spawn"}} if mode == "async" else {}
    vec = gym.make_vec(
        "optics_twin/BeamlineAlign-v0", num_envs=2, vectorization_mode=mode, beamline=str(SYSTEM1), **kwargs
    )
    obs, _ = vec.reset(seed=0)
    obs, rewards, *_ = vec.step(vec.action_space.sample())
    assert obs["desired_goal"].shape == (2, 4) and np.isfinite(rewards).all()
    vec.close()


def test_a_wider_camera_sees_the_spot_the_sensor_loses_and_nothing_else_changes():
    real = committed("system1")
    wide = real.with_wider_camera(3.0)
    assert (wide.detector.width, wide.detector.height) == (3 * real.detector.width, 3 * real.detector.height)
    tilt = np.zeros((3, 12))
    tilt[:, real.dof_names.index("m1.tilt_x")] = [0.05, 0.1, 0.35]  # deg; the spot leaves the sensor near 0.3
    s_real, v_real = real.state(tilt)
    s_wide, v_wide = wide.state(tilt)
    assert v_real.tolist() == [True, True, False] and v_wide.all()
    assert np.array_equal(s_real[:2], s_wide[:2])  # every ray already on the sensor: the same spot
    # small tilts deflect linearly (2 theta): the spot past the edge lies where the slope says it should
    slope = (s_wide[1, :2] - s_wide[0, :2]) / 0.05
    np.testing.assert_allclose(s_wide[2, :2], s_wide[0, :2] + slope * 0.30, atol=0.02 * np.abs(slope).max())
    off = np.abs(s_wide[2, :2]) > 0.5 * np.array([real.detector.width, real.detector.height])
    assert off.any()
    with pytest.raises(optics_twin.BeamlineError, match="factor >= 1"):
        real.with_wider_camera(0.5)


def test_a_start_window_keeps_starts_and_targets_on_the_sensor():
    real = committed("system1")
    half = np.array([real.detector.width, real.detector.height]) / 2
    wide = BeamlineAlignVector(num_envs=64, beamline=real.with_wider_camera(3.0))
    obs, _ = wide.reset(seed=0)
    assert (np.abs(obs["desired_goal"][:, :2]) > half).any(1).any()  # without it, targets off the sensor
    kept = BeamlineAlignVector(num_envs=64, beamline=real.with_wider_camera(3.0), start_window=tuple(half))
    obs, _ = kept.reset(seed=0)
    for goal in ("achieved_goal", "desired_goal"):
        assert (np.abs(obs[goal][:, :2]) <= half + 1e-6).all()
    with pytest.raises(ValueError, match="start_window"):
        BeamlineAlignVector(num_envs=2, beamline=str(SYSTEM1), start_window=(0.0, 1.0))


def test_past_the_edge_reads_as_the_real_camera_on_its_sensor_and_as_the_wider_one_beyond():
    from optics_twin.backends import PastTheEdgeBackend, RaytraceBackend
    from optics_twin.camera_view import CameraView

    real = committed("system1")
    near, far = RaytraceBackend(real), RaytraceBackend(real.with_wider_camera(3.0))
    merged = PastTheEdgeBackend(CameraView(far, (real.detector.width, real.detector.height)))
    tilt = np.zeros((60, 12))
    tilt[:, real.dof_names.index("m1.tilt_x")] = np.linspace(0.0, 0.4, 60)  # deg: the spot walks off the sensor
    (s_real, v_real), (s_wide, v_wide), (s, v) = near.state(tilt), far.state(tilt), merged.state(tilt)
    assert v_wide.all() and not v_real.all() and v.all()
    np.testing.assert_array_equal(s[v_real], s_real[v_real])
    np.testing.assert_array_equal(s[~v_real], s_wide[~v_real])
    cut = v_real & (np.abs(s_real - s_wide).max(1) > 1e-3)  # spots the edge cuts: the real camera's reading
    assert cut.any() and np.array_equal(s[cut], s_real[cut])
    assert merged.beamline.detector.width == 3 * real.detector.width
    with pytest.raises(ValueError, match="within its detector"):  # a trace cannot read a camera wider than its own
        CameraView(near, (real.detector.width * 3.0, real.detector.height))


def test_past_the_edge_on_randomised_machines_reads_each_machine_as_two_cameras_would():
    from optics_twin.backends import PastTheEdgeBackend
    from optics_twin.camera_view import CameraView
    from optics_twin.randomize import RandomizationSpec, RandomizedBackend

    real = committed("system1")
    spec = RandomizationSpec.read(REPO / "beamlines" / "randomization.yaml")
    assert spec.noise.any()  # the readout noise is drawn once per reading, for both cameras
    near = RandomizedBackend(real, spec, seed=3)
    far = RandomizedBackend(real.with_wider_camera(3.0), spec, seed=3)
    wide = RandomizedBackend(real.with_wider_camera(3.0), spec, seed=3)
    merged = PastTheEdgeBackend(CameraView(wide, (real.detector.width, real.detector.height)))
    tilt = np.zeros((8, 12))
    tilt[:, real.dof_names.index("m1.tilt_x")] = np.linspace(0.0, 0.4, 8)  # deg: on the sensor, then off it
    for rows in (np.arange(8), np.array([1, 5])):
        for backend in (near, far, merged):
            backend.new_episodes(rows, 8)
        (s_real, v_real), (s_wide, v_wide), (s, v) = near.state(tilt), far.state(tilt), merged.state(tilt)
        assert v_real.any() and not v_real.all() and v_wide.all() and v.all()
        np.testing.assert_array_equal(s[v_real], s_real[v_real])  # the same machines and the same noise
        np.testing.assert_array_equal(s[~v_real], s_wide[~v_real])
