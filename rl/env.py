"""The alignment task as a Gymnasium environment: move a beamline's mirrors until the spot is the target.

``BeamlineAlign`` follows the goal-conditioned convention of Gymnasium-Robotics and stable-baselines3's
``HerReplayBuffer`` (Gymnasium 1.x has no GoalEnv class; the convention is the Dict observation and the
vectorised ``compute_reward``). ``BeamlineAlignVector`` is the same task for N environments whose step
is one batched backend call.

Spaces (all float32, finite):

* ``observation``: ``[cx, cy, a, b, q_1 .. q_D]``: the spot state (mm) and the adjustable DOFs'
  positions scaled to [-1, 1] over their ranges. The positions are what a beamline's motor encoders
  report; without them a policy cannot know that a move will hit a range limit.
* ``achieved_goal``: the spot state ``[cx, cy, a, b]`` (mm).
* ``desired_goal``: the target state (mm).
  State bounds are the detector's: cx in [-w/2, w/2], cy in [-h/2, h/2], a in [0, w], b in [0, h]
  (a 2-sigma half-width of hits on a sensor of width w cannot exceed w).
* action: Box [-1, 1]^D. Action ``u`` moves DOF j by ``u_j * step_j`` (mm or degrees; ``step`` from
  the YAML, default half the range's width, as the paper's actions of up to 1 mm and 1 degree);
  positions are clipped to the motors' travel, the DOF ranges (or ``travel`` times them about their
  centres: the paper's code adds its moves unbounded), ``info["clipped"]`` says which DOFs hit a limit,
  and the observation's positions run over [-travel, travel]. ``info["flux"]``: the fraction of
  launched rays on the sensor (0-1) where the backend traces rays (NaN for a surrogate), for slits and
  apertures; the observation keeps the paper's four numbers.

Reward: ``-WMAE(achieved, desired)`` with WMAE = mean(|dcx|, |dcy|) + beta * mean(|da|, |db|), beta = 2
(the paper's eq. 3), in mm. Termination: WMAE <= epsilon (default 0.05 mm; ``info["is_success"]``), or
the beam lost: then the reward is ``lost_penalty`` (default -(w + h), worse than any spot on the
sensor can score), the achieved goal is zeros and ``info["beam_lost"]`` is True. Truncation: after
``max_steps`` steps (default 50). Rewards are never NaN.

Reset: the initial DOFs are drawn uniformly inside the ranges and the target is the state of another
uniform draw (so it is reachable), both with the env's seeded RNG and both redrawn until the beam
arrives; options ``initial_dofs`` (D,), ``target_dofs`` (D,) or ``target_state`` (4,) fix them.
"""

from __future__ import annotations

import copy
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from optics_twin.backends import Backend, make_backend
from optics_twin.errors import UsageError  # a ValueError: what gymnasium users catch

_MAX_DRAWS = 200


def _check_number(name: str, value, low: float | None = None, strict: bool = False) -> None:
    """A finite number (and above ``low``), or a ValueError naming it: NaN parameters make NaN rewards."""
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float | np.integer | np.floating)
        or not np.isfinite(value)
    ):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if low is not None and (value <= low if strict else value < low):
        raise ValueError(f"{name} must be {'>' if strict else '>='} {low}, got {value!r}")


def wmae(achieved: np.ndarray, desired: np.ndarray, beta: float = 2.0) -> np.ndarray:
    """Weighted mean absolute error (mm): mean centre error + beta * mean semi-axis error, over the last axis."""
    diff = np.abs(np.asarray(achieved, float) - np.asarray(desired, float))
    return diff[..., 0:2].mean(-1) + beta * diff[..., 2:4].mean(-1)


def _lost_flags(info: Any, shape: tuple) -> np.ndarray:
    """``beam_lost`` from one info dict, a list/array of them (as HER buffers pass), or None."""
    if info is None:
        return np.zeros(shape, bool)
    if isinstance(info, dict):
        return np.broadcast_to(np.asarray(info.get("beam_lost", False), bool), shape)
    return np.array([bool(i.get("beam_lost", False)) for i in np.ravel(info)], bool).reshape(shape)


MIN_SEMI_AXIS = 1e-3  # mm: a target's a and b must be > 0 (a box goal drawn from the box's 0 is moved up to it)


def box_goals(rng: np.random.Generator, low: np.ndarray, high: np.ndarray, n: int) -> np.ndarray:
    """``n`` targets (n, 4) mm as the paper's code draws its goals (``BeamEnv.get_goal`` in
    github.com/sygogo/alignment_beamlines_rl): cx, cy, a, b each uniform, independently, in [low, high]."""
    goals = rng.uniform(low, high, (n, 4))
    goals[:, 2:] = np.maximum(goals[:, 2:], MIN_SEMI_AXIS)
    return goals


def travel_limits(low: np.ndarray, high: np.ndarray, travel: float) -> tuple[float, np.ndarray, np.ndarray]:
    """``travel`` (>= 1) and the motors' limits (mm, degrees): ``travel`` times the ranges about their centres."""
    _check_number("travel", travel, low=1.0)
    centre, half = (low + high) / 2, (high - low) / 2
    return float(travel), centre - travel * half, centre + travel * half


class AlignmentTask:
    """The task's rules, written once for a batch of N environments (numpy in and out)."""

    def __init__(
        self,
        backend: Backend,
        epsilon: float = 0.05,
        beta: float = 2.0,
        max_steps: int = 50,
        lost_penalty: float | None = None,
        start_window: tuple[float, float] | None = None,
        tolerance=None,
        travel: float = 1.0,
    ):
        _check_number("epsilon", epsilon, low=0.0, strict=True)
        self.tolerance = tolerance  # an rl.tolerance.Tolerance, required beside epsilon where given
        _check_number("beta", beta, low=0.0)
        if lost_penalty is not None:  # a penalty: rewards are never positive, which the critic's clip relies on
            _check_number("lost_penalty", lost_penalty)
            if lost_penalty > 0:
                raise ValueError(f"lost_penalty must be <= 0 (a penalty), got {lost_penalty!r}")
        if isinstance(max_steps, bool) or not isinstance(max_steps, int | np.integer) or max_steps < 1:
            raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
        self.backend = backend
        beamline = backend.beamline
        self.low, self.high = beamline.dof_bounds
        self.steps_per_action = beamline.dof_steps
        # the motors' limits: the ranges, or travel times them about their centres (starts stay in the ranges)
        self.travel, self.move_low, self.move_high = travel_limits(self.low, self.high, travel)
        self.epsilon, self.beta, self.max_steps = float(epsilon), float(beta), int(max_steps)
        w, h = beamline.detector.width, beamline.detector.height
        self.lost_penalty = float(-(w + h) if lost_penalty is None else lost_penalty)
        self.state_low = np.array([-w / 2, -h / 2, 0.0, 0.0], np.float32)
        self.state_high = np.array([w / 2, h / 2, w, h], np.float32)
        self.n_dofs = len(self.low)
        if start_window is not None:
            for value in start_window:
                _check_number("start_window", value, low=0.0, strict=True)
        self.start_window = None if start_window is None else np.asarray(start_window, float)
        self.last_flux: np.ndarray | None = None  # the last measurement's flux (0-1) where the backend gives one
        # (low, high) states, mm: targets drawn as the paper's code draws its goals (rl.evaluate.paper_goal_box)
        self.goal_box: tuple[np.ndarray, np.ndarray] | None = None

    # --- rules ----------------------------------------------------------------------------------
    def reward(self, achieved, desired, lost) -> np.ndarray:
        return np.where(lost, self.lost_penalty, -wmae(achieved, desired, self.beta)).astype(np.float32)

    def success(self, achieved, desired, lost) -> np.ndarray:
        reached = ~lost & (wmae(achieved, desired, self.beta) <= self.epsilon)
        if self.tolerance is not None:
            reached = reached & self.tolerance.within(achieved, desired)
        return reached

    def normalised(self, dofs: np.ndarray) -> np.ndarray:
        return (2.0 * (dofs - self.low) / (self.high - self.low) - 1.0).astype(np.float32)

    def measure(self, dofs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The backend's states (n, 4) mm and beam-arrived flags (n,) for DOFs (n, D); a row that is not
        finite (a broken backend) counts as beam lost and reads zero, so no NaN reaches an observation."""
        states, valid = self.backend.state(dofs)
        flux = getattr(self.backend, "last_flux", None)  # the ray-tracing backends report it; a surrogate cannot
        self.last_flux = np.asarray(flux, float) if flux is not None and np.shape(flux) == np.shape(valid) else None
        states = np.asarray(states, float)
        valid = np.asarray(valid, bool) & np.isfinite(states).all(axis=-1)
        return np.where(valid[..., None], states, 0.0), valid

    # --- sampling -------------------------------------------------------------------------------
    def draw_valid(self, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``n`` DOF vectors uniform in the ranges whose beam arrives, and their states; with a
        ``start_window`` (half-widths, mm), only those whose spot centre lies inside it."""
        dofs, states = np.empty((n, self.n_dofs)), np.empty((n, 4))
        filled = 0
        for _ in range(_MAX_DRAWS):
            candidates = rng.uniform(self.low, self.high, (2 * (n - filled), self.n_dofs))
            s, valid = self.measure(candidates)
            if self.start_window is not None:
                valid &= (np.abs(s[:, :2]) <= self.start_window).all(1)
            take = np.flatnonzero(valid)[: n - filled]
            dofs[filled : filled + len(take)], states[filled : filled + len(take)] = candidates[take], s[take]
            filled += len(take)
            if filled == n:
                return dofs, states
        raise RuntimeError(f"{self.backend.beamline.path}: the beam was lost in almost every random configuration")

    def initial(self, rng: np.random.Generator, n: int, options: dict | None):
        """Initial DOFs, states and target states for ``n`` episodes (options fix any of them)."""
        options = options or {}
        unknown = set(options) - {"initial_dofs", "target_dofs", "target_state"}
        if unknown:
            raise UsageError(
                f"unknown reset options {sorted(unknown)}; expected initial_dofs, target_dofs or target_state"
            )
        for key, size in (("initial_dofs", self.n_dofs), ("target_dofs", self.n_dofs), ("target_state", 4)):
            if key in options:
                value = np.asarray(options[key], float)
                if value.shape[-1:] != (size,) or not np.isfinite(value).all():
                    raise UsageError(f"options[{key!r}] must be {size} finite numbers, got {options[key]!r}")
        if "target_state" in options:
            target = np.asarray(options["target_state"], float)
            if (target[..., 2:] <= 0).any():
                raise UsageError("options['target_state']: the semi-axes a, b must be > 0 mm")
            if (target < self.state_low).any() or (target > self.state_high).any():
                raise UsageError(
                    f"options['target_state'] {target.tolist()}: off the sensor (centre within "
                    f"+-{self.state_high[0]:g} x +-{self.state_high[1]:g} mm, semi-axes at most its width and height)"
                )
        for key in ("initial_dofs", "target_dofs"):
            if key in options:
                value = np.asarray(options[key], float)
                out = (value < self.low - 1e-12) | (value > self.high + 1e-12)
                if out.any():
                    raise UsageError(f"options[{key!r}]: outside the DOF ranges (offsets from nominal, mm and degrees)")
        if "initial_dofs" in options:
            dofs = np.broadcast_to(np.asarray(options["initial_dofs"], float), (n, self.n_dofs)).copy()
            states, valid = self.measure(dofs)
            if not valid.all():
                raise UsageError("options['initial_dofs']: the beam does not reach the detector there")
        else:
            dofs, states = self.draw_valid(rng, n)
        if "target_state" in options:
            targets = np.broadcast_to(np.asarray(options["target_state"], float), (n, 4)).copy()
        elif "target_dofs" in options:
            t_dofs = np.broadcast_to(np.asarray(options["target_dofs"], float), (n, self.n_dofs))
            targets, valid = self.measure(t_dofs)
            if not valid.all():
                raise UsageError("options['target_dofs']: the beam does not reach the detector there")
        elif self.goal_box is not None:
            targets = box_goals(rng, *self.goal_box, n)
        else:
            targets = self.draw_valid(rng, n)[1]
        return dofs, states, targets

    def with_travel(self, travel: float) -> AlignmentTask:
        """The same task (backend, rules, goals) with the motors' travel ``travel`` times the DOF ranges."""
        task = copy.copy(self)
        task.travel, task.move_low, task.move_high = travel_limits(self.low, self.high, travel)
        return task

    def move(self, dofs: np.ndarray, actions: np.ndarray):
        """Apply actions in [-1, 1]: new DOFs (clipped to the motors' travel, ``move_low`` to ``move_high``:
        the ranges unless ``travel`` > 1) and which DOFs were clipped.

        Raises ValueError for actions of the wrong shape or with NaN or inf (they would otherwise put
        NaN in every later observation)."""
        actions = np.asarray(actions, float)
        if actions.shape != np.shape(dofs):
            raise ValueError(f"actions of shape {actions.shape}, expected {np.shape(dofs)} (one per DOF)")
        if not np.isfinite(actions).all():
            raise ValueError("actions must be finite numbers in [-1, 1] (got NaN or inf)")
        actions = np.clip(actions, -1.0, 1.0)
        wanted = dofs + actions * self.steps_per_action
        moved = np.clip(wanted, self.move_low, self.move_high)
        return moved, moved != wanted


class BeamlineAlign(gym.Env):
    """Align one beamline: see the module docstring for spaces, reward, termination and reset.

    Args:
        beamline: YAML path (or a loaded :class:`optics_twin.Beamline`).
        backend: ``"raytrace"`` or ``"surrogate"`` (or a backend object).
        surrogate: checkpoint path, for the surrogate backend.
        epsilon: success threshold on WMAE (mm). beta: weight of the semi-axes in WMAE.
        max_steps: episode length limit. lost_penalty: reward when the beam is lost (default -(w + h)).
        n_rays: rays per trace for the raytrace backend (default: the YAML's).
        device: torch device the backend computes on (default CPU), e.g. "cuda".
        start_window: half-width and half-height (mm) of the region of the detector where drawn initial
            and target spots must be centred (default: anywhere the beam arrives); with a backend whose
            camera is wider than the real one (``Beamline.with_wider_camera``), episodes start and aim
            on the real sensor but do not end when the spot strays past its edge.
        tolerance: an :class:`rl.tolerance.Tolerance` (or its text, ``"cx=0.002,a=10%"``) also required for
            success, per quantity; the reward stays the paper's.
        travel: the motors' limits as a multiple (>= 1) of each DOF range about its centre (default 1: moves
            stop at the ranges; initial configurations and reachable targets are drawn in the ranges either way).
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        beamline="beamlines/system1.yaml",
        backend: str | Backend = "raytrace",
        surrogate: str | None = None,
        epsilon: float = 0.05,
        beta: float = 2.0,
        max_steps: int = 50,
        lost_penalty: float | None = None,
        n_rays: int | None = None,
        device: str | None = None,
        start_window: tuple[float, float] | None = None,
        tolerance=None,
        travel: float = 1.0,
    ):
        if isinstance(backend, str):
            options = {"n_rays": n_rays, "device": device} if backend == "raytrace" else {"device": device}
            backend = make_backend(backend, beamline, surrogate, **options)
        if isinstance(tolerance, str):
            from rl.tolerance import Tolerance

            tolerance = Tolerance.parse(tolerance)
        self.task = AlignmentTask(backend, epsilon, beta, max_steps, lost_penalty, start_window, tolerance, travel)
        self.beamline = backend.beamline
        self.dof_names = self.beamline.dof_names
        self.observation_space, self.action_space = _spaces(self.task)
        self._dofs: np.ndarray = np.zeros(0)  # set by reset()
        self._state: np.ndarray = np.zeros(0)
        self._target: np.ndarray = np.zeros(0)
        self._steps = 0

    @property
    def backend(self) -> Backend:
        return self.task.backend

    def compute_reward(self, achieved_goal, desired_goal, info) -> np.ndarray:
        """Reward for (batches of) achieved and desired goals; ``info`` carries ``beam_lost``."""
        lost = _lost_flags(info, np.shape(achieved_goal)[:-1])
        return self.task.reward(achieved_goal, desired_goal, lost)

    def compute_terminated(self, achieved_goal, desired_goal, info) -> np.ndarray:
        """Terminated: goal reached (WMAE <= epsilon) or beam lost."""
        lost = _lost_flags(info, np.shape(achieved_goal)[:-1])
        return self.task.success(achieved_goal, desired_goal, lost) | lost

    def compute_truncated(self, achieved_goal, desired_goal, info) -> np.ndarray:
        """Truncated: the step count in ``info["step"]`` reached ``max_steps``."""
        shape = np.shape(achieved_goal)[:-1]
        if info is None:
            return np.zeros(shape, bool)
        steps = info.get("step", 0) if isinstance(info, dict) else [i.get("step", 0) for i in np.ravel(info)]
        return np.broadcast_to(np.asarray(steps) >= self.task.max_steps, shape).copy()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        dofs, states, targets = self.task.initial(self.np_random, 1, options)
        self._dofs, self._state, self._target, self._steps = dofs[0], states[0], targets[0], 0
        obs = self._observation(False)
        return obs, self._info(obs, False, np.zeros(self.task.n_dofs, bool))

    def step(self, action):
        if not self._dofs.size:  # reset() has not been called
            raise RuntimeError("call reset() before step()")
        dofs, clipped = self.task.move(self._dofs[None], np.asarray(action)[None])
        states, valid = self.task.measure(dofs)
        self._dofs, self._state, self._steps = dofs[0], states[0], self._steps + 1
        lost = bool(~valid[0])
        obs = self._observation(lost)
        # reward and success from the float32 goals in the observation, as HER will recompute them
        reward = float(self.task.reward(obs["achieved_goal"], obs["desired_goal"], lost))
        success = bool(self.task.success(obs["achieved_goal"], obs["desired_goal"], lost))
        terminated = success or lost
        truncated = (self._steps >= self.task.max_steps) and not terminated
        return obs, reward, terminated, truncated, self._info(obs, lost, clipped[0])

    def _observation(self, lost: bool) -> dict:
        state = np.zeros(4) if lost else self._state
        return _observation(self.task, state[None], self._dofs[None], self._target[None], 0)

    def _info(self, obs: dict, lost: bool, clipped: np.ndarray) -> dict:
        achieved, desired = obs["achieved_goal"], obs["desired_goal"]
        flux = self.task.last_flux
        return {
            "wmae": float(wmae(achieved, desired, self.task.beta)) if not lost else float("inf"),
            "is_success": bool(self.task.success(achieved, desired, lost)),
            "beam_lost": lost,
            "clipped": clipped,
            "dofs": self._dofs.copy(),
            "step": self._steps,
            "flux": float(flux[0]) if flux is not None else float("nan"),
        }


class BeamlineAlignVector(VectorEnv):
    """N alignment environments stepped together: each step is one batched backend call.

    Same spaces, rules and arguments as :class:`BeamlineAlign` (plus ``num_envs``). Sub-environments
    reset on the step after their episode ends (Gymnasium's next-step autoreset, as its Sync and Async
    vector environments do by default): that step returns the new episode's first observation, reward
    0 and neither terminated nor truncated. ``info`` holds arrays over environments.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, **kwargs):
        env = BeamlineAlign(**kwargs)  # builds the backend and spaces once
        self.task, self.beamline, self.dof_names = env.task, env.beamline, env.dof_names
        self.num_envs = num_envs
        self.single_observation_space, self.single_action_space = env.observation_space, env.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.compute_reward, self.compute_terminated = env.compute_reward, env.compute_terminated
        self._dofs: np.ndarray = np.zeros(0)  # set by reset()
        self._states: np.ndarray = np.zeros(0)
        self._targets: np.ndarray = np.zeros(0)
        self._steps = np.zeros(num_envs, np.int64)
        self._lost = self._done = np.zeros(num_envs, bool)

    @property
    def backend(self) -> Backend:
        return self.task.backend

    def _new_machines(self, rows: np.ndarray) -> None:
        """A randomised backend draws another machine for each episode that starts (docs/sim2real.md)."""
        if hasattr(self.backend, "new_episodes"):
            self.backend.new_episodes(rows, self.num_envs)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._new_machines(np.arange(self.num_envs))
        self._dofs, self._states, self._targets = self.task.initial(self.np_random, self.num_envs, options)
        self._steps[:] = 0
        self._lost = np.zeros(self.num_envs, bool)
        self._done = np.zeros(self.num_envs, bool)
        obs = self._observations()
        return obs, self._infos(obs, np.zeros((self.num_envs, self.task.n_dofs), bool))

    def step(self, actions):
        if not self._dofs.size:  # reset() has not been called
            raise RuntimeError("call reset() before step()")
        dofs, clipped = self.task.move(self._dofs, actions)
        states, valid = self.task.measure(dofs)
        flux = self.task.last_flux
        self._flux = flux.copy() if flux is not None else np.full(len(valid), np.nan)
        self._dofs, self._states, self._lost = dofs, states, ~valid
        self._steps += 1
        restart = self._done
        if restart.any():  # next-step autoreset of the environments that ended on the last step
            self._new_machines(np.flatnonzero(restart))
            d, s, t = self.task.initial(self.np_random, int(restart.sum()), None)
            self._dofs[restart], self._states[restart], self._targets[restart] = d, s, t
            self._steps[restart], self._lost[restart] = 0, False
            clipped[restart] = False
            self._flux[restart] = np.nan  # a new episode's first reading: its flux is not this step's
        obs = self._observations()
        rewards = self.task.reward(obs["achieved_goal"], obs["desired_goal"], self._lost)
        terminated = self.task.success(obs["achieved_goal"], obs["desired_goal"], self._lost) | self._lost
        truncated = (self._steps >= self.task.max_steps) & ~terminated
        rewards[restart], terminated[restart], truncated[restart] = 0.0, False, False
        self._done = terminated | truncated
        return obs, rewards, terminated, truncated, self._infos(obs, clipped)

    def _observations(self) -> dict:
        states = np.where(self._lost[:, None], 0.0, self._states)
        return _observation(self.task, states, self._dofs, self._targets, None)

    def _infos(self, obs: dict, clipped: np.ndarray) -> dict:
        achieved, desired = obs["achieved_goal"], obs["desired_goal"]
        flux = getattr(self, "_flux", None)
        return {
            "wmae": np.where(self._lost, np.inf, wmae(achieved, desired, self.task.beta)),
            "is_success": self.task.success(achieved, desired, self._lost),
            "beam_lost": self._lost.copy(),
            "clipped": clipped,
            "dofs": self._dofs.copy(),
            "step": self._steps.copy(),
            "flux": flux.copy()
            if flux is not None and len(flux) == len(self._lost)
            else np.full(len(self._lost), np.nan),
        }


def _spaces(task: AlignmentTask):
    goal = spaces.Box(task.state_low, task.state_high, dtype=np.float32)
    positions = np.full(task.n_dofs, task.travel, np.float32)  # scaled over the ranges: [-travel, travel]
    obs_low = np.concatenate([task.state_low, -positions])
    obs_high = np.concatenate([task.state_high, positions])
    observation = spaces.Dict(
        {
            "observation": spaces.Box(obs_low, obs_high, dtype=np.float32),
            "achieved_goal": goal,
            "desired_goal": goal,
        }
    )
    action = spaces.Box(-1.0, 1.0, (task.n_dofs,), dtype=np.float32)
    return observation, action


def _observation(task: AlignmentTask, states, dofs, targets, index) -> dict:
    """Observation dict for a batch; ``index`` 0 takes the single environment's row."""
    states = np.clip(states, task.state_low, task.state_high).astype(np.float32)
    targets = np.clip(targets, task.state_low, task.state_high).astype(np.float32)
    obs = np.concatenate([states, task.normalised(dofs)], axis=1)
    out = {"observation": obs, "achieved_goal": states, "desired_goal": targets}
    return {k: v[index] for k, v in out.items()} if index is not None else out
