"""Train an alignment agent: DDPG with the action-attentive actor and hindsight experience replay.

    python -m rl.train --beamline beamlines/system1.yaml --backend raytrace --agent attention --seed 42
    python -m rl.train --beamline beamlines/system2.yaml --backend surrogate --surrogate CKPT --agent ddpg
    python -m rl.train --resume runs/system1-attention-42

Readable top to bottom: build the vectorised environments (one batched trace per step for all of
them), collect episodes with exploration noise into the hindsight buffer, update the agent, and every
``--eval-every`` steps evaluate the deterministic policy on a fixed seeded set of (initial, target)
pairs with the paper's metrics. The checkpoint kept as ``best.pt`` is the best by that evaluation
(coverage, then fewer steps), not by the noisy training return; ``last.pt`` and ``buffer.npz`` allow
``--resume``. Metrics go to ``metrics.csv`` and TensorBoard event files in the run directory, and a
learning-curve plot ``learning_curve.png`` is drawn at the end.

Units: the environment's (mm, degrees); see docs/agents.md for every option.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from optics_twin import cli
from optics_twin.backends import BACKENDS, make_backend
from optics_twin.beamline import load
from optics_twin.camera_view import CameraView
from optics_twin.checkpoint_io import check_same_beamline
from optics_twin.cli import option
from optics_twin.errors import CheckpointError, OpticsTwinError, UsageError, error_exit
from optics_twin.npz import load_arrays
from rl import checkpoints, run_folder
from rl.agents import ACTORS, DDPG, DDPGConfig, HindsightBuffer
from rl.aligners.policy import PolicyView
from rl.env import AlignmentTask, BeamlineAlignVector
from rl.evaluate import evaluation_pairs, paper_goal_box, run_episodes
from rl.learning_curves import plot_learning_curve


@dataclass
class TrainConfig:
    """Every option of a training run, each declared once: the default, its help with the unit and the type
    that checks its range (``cli.option``); the command line is generated from these fields and the agent's
    (:class:`~rl.agents.DDPGConfig`), and a saved ``config.json`` is checked against them."""

    beamline: str = option("beamline YAML file", default="beamlines/system1.yaml")
    backend: str = option("environment: the ray tracer or a surrogate", default="raytrace", choices=BACKENDS)
    surrogate: str | None = option("surrogate checkpoint, for --backend surrogate", cli.existing_file, default=None)
    agent: str = option(
        "the actor: attention (the paper's), no-attention (its ablation) or ddpg (plain)",
        default="attention",
        choices=ACTORS,
    )
    seed: int = option("seed of everything random in the run", cli.seed, default=42)
    device: str = option("torch device of the networks and the backend", cli.device, default="cpu")
    # with 0.4 updates each, 250 000 transitions are the paper's 100 000 updates
    total_steps: int = option("environment transitions to collect in all", cli.int_range(1, 10**9), default=250_000)
    num_envs: int = option(
        "environments stepped together (one batched trace per step)", cli.int_range(1, 4096), default=16
    )
    max_steps: int = option("training episode length, steps", cli.int_range(1, 1000), default=50)
    epsilon: float = option(
        "training success threshold on WMAE, mm", cli.float_range(0, 1000, low_open=True), default=0.05
    )
    observe_dofs: bool = option(
        "give the actor the motor positions too (the paper's input is [s_t; s_e])", default=False
    )
    observe_moves: bool = option(
        "give the actor the moves since the episode began (what encoders report; docs/sim2real.md)", default=False
    )
    randomize: str | None = option(
        "domain-randomisation spec (YAML; docs/sim2real.md): each episode another machine",
        cli.existing_file,
        default=None,
    )
    camera_scale: float = option(
        "train with a camera this many times wider and higher (>= 1): exploration that carries the spot past "
        "the sensor's edge does not end the episode; starts, targets and evaluation stay on the file's camera",
        cli.float_range(0, 100, low_open=True),
        default=1.0,
    )
    paper_goals: str | None = option(
        "draw every target (training episodes and the selection pairs) as the paper's code does: cx, cy, a, b "
        "each uniform in the box of this dataset's states (NPZ, e.g. data/reference/system1_zemax.npz), not "
        "the spot of a configuration (docs/benchmark.md)",
        cli.existing_file,
        default=None,
    )
    travel: float = option(
        "the motors' travel as a multiple of each DOF range about its centre (>= 1): moves stop there, not at "
        "the ranges (the paper's code adds its moves unbounded); starts stay in the ranges; rl.evaluate and "
        "rl.benchmark move the agent so, rl.align and rl.transfer keep a machine's ranges",
        cli.float_range(1, 100),
        default=1.0,
    )
    her_ratio: float = option(
        "fraction of sampled transitions relabelled with a future goal", cli.probability, default=0.8
    )
    lr_anneal_from: int | None = option(  # None: constant learning rates (learning_rate_factor)
        "from this transition on, the actor's and critic's learning rates fall linearly to --lr-anneal-to "
        "times theirs at --total-steps (a resumed run may add it)",
        cli.nonnegative_int,
        default=None,
    )
    lr_anneal_to: float = option(
        "fraction of the learning rates left at --total-steps (with --lr-anneal-from)", cli.probability, default=0.1
    )
    buffer_episodes: int = option("episodes the replay buffer holds", cli.int_range(1, 10**7), default=20_000)
    learning_starts: int = option(
        "transitions collected before the first update", cli.int_range(0, 10**9), default=2_000
    )
    updates_per_step: float = option(  # the paper: 20 updates per 50-step episode
        "gradient updates per collected transition", cli.float_range(0, 100, low_open=True), default=0.4
    )
    eval_every: int = option("transitions between evaluations", cli.int_range(1, 10**9), default=5_000)
    eval_episodes: int = option(
        "fixed (initial, target) pairs of each evaluation", cli.int_range(1, 100_000), default=200
    )
    eval_max_steps: int = option("steps per evaluation episode", cli.int_range(1, 1000), default=10)
    eval_epsilon: float = option(
        "evaluation success threshold on WMAE, mm", cli.float_range(0, 1000, low_open=True), default=0.1
    )
    eval_seed: int = option("seed of the evaluation pairs", cli.seed, default=12345)
    run_dir: str | None = option("run folder (default runs/<beamline>-<agent>-<seed>)", cli.output_folder, default=None)
    ddpg: DDPGConfig = field(default_factory=DDPGConfig)


DDPG_FIELDS = frozenset(f.name for f in dataclasses.fields(DDPGConfig))


class Interrupted(Exception):
    """Training stopped by Ctrl-C (SIGINT) after saving a resumable checkpoint."""

    def __init__(self, run_dir: Path, step: int):
        super().__init__(f"interrupted at step {step}")
        self.run_dir, self.step = run_dir, step


def memory_needed(config: TrainConfig, state_dim: int, n_dofs: int) -> tuple[int, int]:
    """Bytes of the replay buffer (HindsightBuffer's float32 arrays) and, roughly, of the networks: actor,
    critic, their targets and Adam's two moments, three hidden layers each."""
    steps = config.max_steps
    per_episode = 4 * ((steps + 1) * (state_dim + 4) + 4 + steps * n_dofs) + steps + 8
    networks = 6 * 4 * (3 * config.ddpg.hidden**2 + config.ddpg.hidden * (2 * state_dim + 2 * n_dofs + 8))
    return config.buffer_episodes * per_episode, networks


def check_memory(config: TrainConfig, state_dim: int, n_dofs: int) -> None:
    """Refuse, before allocating, a buffer and networks that need more than 80 % of this machine's memory."""
    buffer, networks = memory_needed(config, state_dim, n_dofs)
    try:
        physical = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # not a POSIX system: no check
        return
    if buffer + networks > 0.8 * physical:
        raise UsageError(
            f"--buffer-episodes {config.buffer_episodes} and --hidden {config.ddpg.hidden} need about "
            f"{(buffer + networks) / 2**30:.1f} GiB (buffer {buffer / 2**30:.1f}, networks {networks / 2**30:.1f}); "
            f"this machine has {physical / 2**30:.1f} GiB"
        )


@dataclass
class EpisodeRecord:
    """One environment's episode so far, as the hindsight buffer stores it: the policy states and the spots
    (T + 1 each), the goal, the actions and beam-lost flags (T each), and the return."""

    states: list[np.ndarray]
    achieved: list[np.ndarray]
    desired: np.ndarray
    actions: list[np.ndarray] = field(default_factory=list)
    lost: list[bool] = field(default_factory=list)
    total_return: float = 0.0


def train(config: TrainConfig, resume: bool = False, overwrite: bool = False) -> Path:
    """Train an agent as ``config`` says; returns the run folder (see :mod:`rl.run_folder` for its rules).

    The run folder is locked for the whole run (:class:`rl.run_folder.RunLock`): a second trainer on it
    is refused."""
    beamline_name = Path(config.beamline).stem
    run_dir = Path(config.run_dir or f"runs/{beamline_name}-{config.agent}-{config.seed}")
    saved_config = json.loads((run_dir / "config.json").read_text()) if resume else None
    run_folder.check(run_dir, asdict(config), resume, overwrite, saved_config)
    with run_folder.RunLock(run_dir):
        return _train(config, resume, overwrite, run_dir, saved_config)


def _train(config: TrainConfig, resume: bool, overwrite: bool, run_dir: Path, saved_config: dict | None) -> Path:
    # exploration may carry the spot past the sensor's edge; checked before anything is written
    camera = training_view(config)
    run_folder.check(run_dir, asdict(config), resume, overwrite, saved_config)  # again, now that it is locked
    run = Training(config, run_dir, camera)
    if resume and not run.restore():
        return run_dir
    run_folder.prepare(run_dir, asdict(config), resume, overwrite, saved_config)  # everything checked: now write
    run.begin(run_folder.RunLog(run_dir, resume_step=run.step if resume else None))
    try:
        while run.step < config.total_steps:
            run.collect()
            run.learn()
            run.report()
            if run.step % config.eval_every < config.num_envs or run.step >= config.total_steps:
                run.evaluate_and_checkpoint()
    except KeyboardInterrupt:
        run.stop()
        raise Interrupted(run_dir, run.step) from None
    run.finish()
    plot_learning_curve(run_dir)
    return run_dir


class Training:
    """A run in progress: its environments (N copies stepped as one batched backend call), the agent, the
    hindsight buffer, the episodes under construction and the counters. :func:`train` drives it, one
    batch of transitions at a time: :meth:`collect`, :meth:`learn`, :meth:`report`, and at every
    ``eval_every`` transitions :meth:`evaluate_and_checkpoint`."""

    def __init__(self, config: TrainConfig, run_dir: Path, camera: CameraView | None):
        self.config, self.run_dir = config, run_dir
        torch.manual_seed(config.seed)
        self.rng = np.random.default_rng(config.seed)
        backend = training_backend(config, camera) if config.randomize or camera else config.backend
        self.envs = BeamlineAlignVector(
            num_envs=config.num_envs,
            beamline=config.beamline,
            backend=backend,
            surrogate=config.surrogate,
            epsilon=config.epsilon,
            max_steps=config.max_steps,
            device=config.device,
            travel=config.travel,
            **(on_the_real_camera(camera) if camera else {}),
        )
        self.task, self.beamline = self.envs.task, self.envs.beamline
        if config.randomize or camera:  # evaluate on the file's machine, seen through the file's camera
            self.beamline = load(config.beamline) if camera else self.beamline
            self.task = AlignmentTask(
                make_backend("raytrace", self.beamline),
                epsilon=config.epsilon,
                max_steps=config.max_steps,
                travel=config.travel,
            )
        if config.paper_goals:
            self.task.goal_box = self.envs.task.goal_box = paper_goal_box(self.task, config.paper_goals)
        n_dofs = self.task.n_dofs
        self.view = PolicyView.of(asdict(config))
        state_dim = self.view.state_dim(n_dofs)
        self.eval_pairs = evaluation_pairs(self.task, config.eval_episodes, config.eval_seed)
        self.agent = DDPG(config.agent, state_dim + 4, n_dofs, config.ddpg, device=config.device)
        check_memory(config, state_dim, n_dofs)
        self.buffer = HindsightBuffer(config.buffer_episodes, config.max_steps, state_dim, n_dofs, config.her_ratio)
        self.step, self.episodes, self.updates, self.best = 0, 0, 0, (-1.0, -np.inf)
        self.start_norm = np.zeros((config.num_envs, n_dofs), np.float32)  # where each episode's motors started
        self.current: list[EpisodeRecord] = []
        self.restarting = np.zeros(config.num_envs, bool)
        self.recent: dict[str, list[float]] = {"return": [], "success": [], "final_wmae": [], "lost": []}
        self.smoothed: dict[str, float] = {}  # moving averages of the training figures the progress bar shows
        self.losses: dict[str, float] = {}
        self.last_evaluation: dict = {}
        self.updates_due = 0.0

    # --- resume -------------------------------------------------------------------------------------
    def restore(self) -> bool:
        """Load ``last.pt`` and ``buffer.npz`` of the run folder, everything checked before it is used;
        False where the run is at ``total_steps`` already (said on stderr: nothing to do)."""
        run_dir, buffer = self.run_dir, self.buffer
        saved = checkpoints.load(run_dir / "last.pt")
        check_same_beamline(self.beamline, saved, "run to resume")
        if saved.get("policy_only"):
            raise CheckpointError(f"{run_dir / 'last.pt'}: a policy-only export cannot resume training")
        try:
            self.agent.load_state_dict(saved["agent"])
            stored = load_arrays(  # headers checked, bounded by the buffer these options make, before loading
                run_dir / "buffer.npz",
                (*HindsightBuffer.KEYS, "pair_id"),
                max_bytes=buffer.nbytes + 2**20,
                text=("pair_id",),
                optional=("pair_id",),
            )
            pair_id = str(stored.pop("pair_id")) if "pair_id" in stored else None
            if saved.get("pair_id") and pair_id != saved["pair_id"]:
                raise CheckpointError(
                    f"--resume {run_dir}: last.pt and buffer.npz are from different saves (a run killed between "
                    "writing the two?); the buffer does not belong to the agent, so the run cannot resume"
                )
            buffer.load_state_dict(stored)
        except OpticsTwinError:
            raise
        except (RuntimeError, ValueError, KeyError) as error:
            raise CheckpointError(
                f"--resume {run_dir}: its checkpoint does not fit these options (network or buffer shape; "
                f"{str(error).splitlines()[0][:160]}); resume with the run's own options"
            ) from None
        self.step, self.episodes, self.best = saved["step"], saved["episodes"], tuple(saved["best"])
        self.updates = saved.get("updates", 0)
        self.rng.bit_generator.state = saved["rng"]
        torch.set_rng_state(saved["torch_rng"])
        if self.step >= self.config.total_steps:
            print(
                f"{run_dir}: already at step {self.step} of --total-steps {self.config.total_steps}: nothing to do "
                "(give a larger --total-steps to continue)",
                file=sys.stderr,
            )
            return False
        return True

    # --- the episodes under construction ------------------------------------------------------------
    def begin(self, log: run_folder.RunLog) -> None:
        """Reset every environment (a seed from the run's generator) and start the clock and progress bar."""
        self.log = log
        self.obs, _ = self.envs.reset(seed=int(self.rng.integers(2**31)))
        self.start_norm[:] = self.obs["observation"][:, 4:]
        for i in range(self.config.num_envs):
            self.start_episode(i, self.obs)
        self.started = time.perf_counter()
        name = f"{Path(self.config.beamline).stem} {self.config.agent}"
        self.progress = tqdm(total=self.config.total_steps, initial=self.step, desc=name, unit="step")

    def policy_state(self, obs) -> np.ndarray:
        return self.view.features(obs["achieved_goal"], obs["observation"][:, 4:], self.start_norm)

    def start_episode(self, i: int, obs) -> None:
        self.start_norm[i] = obs["observation"][i, 4:]
        record = EpisodeRecord([self.policy_state(obs)[i]], [obs["achieved_goal"][i]], obs["desired_goal"][i])
        if i < len(self.current):
            self.current[i] = record
        else:
            self.current.append(record)

    # --- the steps of the loop ----------------------------------------------------------------------
    def collect(self) -> None:
        """One step of every environment: the actor with Gaussian exploration noise (untrained during the
        warm-up, as in the paper's code: uniform random moves of up to half a range would lose the beam at
        once); each transition recorded, a finished episode into the hindsight buffer."""
        obs, config = self.obs, self.config
        x = np.concatenate([self.policy_state(obs), obs["desired_goal"]], axis=1)
        actions, _ = self.agent.act(x, self.rng, noise=True)
        next_obs, rewards, terminated, truncated, info = self.envs.step(actions)
        for i in range(config.num_envs):
            if self.restarting[i]:  # next-step autoreset: this step only started a new episode
                self.start_episode(i, next_obs)
                continue
            ep = self.current[i]
            ep.actions.append(actions[i])
            ep.states.append(self.policy_state(next_obs)[i])
            ep.achieved.append(next_obs["achieved_goal"][i])
            ep.lost.append(bool(info["beam_lost"][i]))
            ep.total_return += float(rewards[i])
            if terminated[i] or truncated[i]:
                self.buffer.add_episode(
                    np.array(ep.states), np.array(ep.achieved), ep.desired, np.array(ep.actions), np.array(ep.lost)
                )
                self.episodes += 1
                self.recent["return"].append(ep.total_return)
                self.recent["success"].append(float(info["is_success"][i]))
                self.recent["lost"].append(float(info["beam_lost"][i]))
                if np.isfinite(info["wmae"][i]):
                    self.recent["final_wmae"].append(float(info["wmae"][i]))
        self.restarting = terminated | truncated
        self.obs = next_obs
        self.step += config.num_envs
        self.progress.update(config.num_envs)

    def learn(self) -> None:
        """The updates due for the transitions collected (``updates_per_step`` each), once learning started."""
        config, agent = self.config, self.agent
        if self.step < config.learning_starts or self.buffer.size == 0:
            return
        self.updates_due += config.updates_per_step * config.num_envs
        if config.lr_anneal_from is not None:
            agent.scale_learning_rates(learning_rate_factor(config, self.step))
        while self.updates_due >= 1.0:
            batch = self.buffer.sample(
                config.ddpg.batch_size, self.rng, self.envs.compute_reward, self.envs.compute_terminated
            )
            inputs = agent.inputs(batch["states"], batch["goals"])
            agent.normaliser.update(inputs)
            self.updates_due -= 1.0
            self.losses = agent.update(batch, with_info=self.updates_due < 1.0, inputs=inputs) or self.losses
            self.updates += 1

    def report(self) -> None:
        """Every 20 batches: the training figures of the episodes finished since, to the log and the bar."""
        recent = self.recent
        if not recent["return"] or (self.step // self.config.num_envs) % 20 != 0:
            return
        values: dict[str, float | int | str] = {
            "episodes": self.episodes,
            "return": float(np.mean(recent["return"])),
            "success": float(np.mean(recent["success"])),
            "beam_lost": float(np.mean(recent["lost"])),
            "final_wmae": float(np.median(recent["final_wmae"])) if recent["final_wmae"] else "",
            "updates": self.updates,
            "seconds": time.perf_counter() - self.started,
            **self.losses,
        }
        self.log.log(self.step, "train", values)
        smoothed = self.smoothed
        for key in ("return", "success", "beam_lost", "final_wmae"):
            value = values[key]
            if isinstance(value, float):  # "" where no episode reported it yet
                smoothed[key] = 0.9 * smoothed.get(key, value) + 0.1 * value
        self.progress.set_postfix(
            ret=f"{smoothed['return']:.2f}",
            success=f"{smoothed['success']:.2f}",
            lost=f"{smoothed['beam_lost']:.2f}",
            wmae=f"{smoothed['final_wmae']:.3f}" if "final_wmae" in smoothed else "-",
        )
        self.recent = {k: [] for k in recent}

    def evaluate_and_checkpoint(self) -> None:
        """The deterministic policy on the fixed evaluation pairs; ``best.pt`` where it beats the best so far
        (coverage, then fewer steps), and a resumable ``last.pt`` + ``buffer.npz`` every time."""
        config = self.config
        tqdm.write(f"step {self.step}: evaluating on {len(self.eval_pairs[0])} fixed pairs ...")
        result = run_episodes(
            self.agent, self.task, self.eval_pairs, config.eval_max_steps, config.eval_epsilon, self.view
        )
        evaluation = self.last_evaluation = result.summary()
        seconds = time.perf_counter() - self.started
        self.log.log(self.step, "eval", {**evaluation, "updates": self.updates, "seconds": seconds})
        score = (evaluation["coverage"], -evaluation["avg_k"])
        if score > self.best:
            self.best = score
            self.save("best.pt", evaluation)
        self.save_resumable(evaluation)
        tqdm.write(
            f"step {self.step}: eval coverage {evaluation['coverage']:.3f} avg(k) {evaluation['avg_k']:.2f} "
            f"(eps {config.eval_epsilon}, max-steps {config.eval_max_steps}); best {self.best[0]:.3f}"
        )

    # --- checkpoints --------------------------------------------------------------------------------
    def save(self, name: str, evaluation: dict, pair_id: str | None = None) -> None:
        extra = {
            "step": self.step,
            "episodes": self.episodes,
            "updates": self.updates,
            "best": list(self.best),
            "evaluation": evaluation,
            "rng": self.rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
            "buffer_position": self.buffer.position,
            "buffer_size": self.buffer.size,
        }
        if pair_id:
            extra["pair_id"] = pair_id
        checkpoints.save(self.run_dir / name, self.agent, asdict(self.config), self.beamline, extra)

    def save_resumable(self, evaluation: dict) -> None:
        # the buffer first, then the checkpoint, both carrying one id: a kill between the two writes leaves a
        # pair that resume recognises as mismatched instead of resuming an agent with another save's buffer
        pair_id = os.urandom(8).hex()
        run_folder.save_buffer(self.run_dir / "buffer.npz", {**self.buffer.state_dict(), "pair_id": np.array(pair_id)})
        self.save("last.pt", evaluation, pair_id)

    def stop(self) -> None:
        """Interrupted: a resumable checkpoint of where the run is."""
        self.progress.close()
        self.save_resumable(self.last_evaluation)
        self.log.close()

    def finish(self) -> None:
        self.progress.close()
        self.log.close()


def learning_rate_factor(config: TrainConfig, step: int) -> float:
    """The fraction of the configured learning rates used at transition ``step``: 1 until
    ``lr_anneal_from``, then linearly down to ``lr_anneal_to`` at ``total_steps``."""
    if config.lr_anneal_from is None or step <= config.lr_anneal_from:
        return 1.0
    span = max(config.total_steps - config.lr_anneal_from, 1)
    done = min((step - config.lr_anneal_from) / span, 1.0)
    return 1.0 - (1.0 - config.lr_anneal_to) * done


def training_backend(config: TrainConfig, camera: CameraView | None = None):
    """The backend the episodes are traced with when it is not plain ``--backend``: with
    ``--randomize`` every episode a different machine around the beamline file (traced as one batch);
    with a ``camera`` (``--camera-scale``) the file's camera where it sees the spot and the wider one
    past its edge."""
    from optics_twin.backends import PastTheEdgeBackend, RaytraceBackend

    def machines(beamline):
        if not config.randomize:
            return RaytraceBackend(beamline, device=config.device)
        from optics_twin.randomize import RandomizationSpec, RandomizedBackend

        return RandomizedBackend(beamline, RandomizationSpec.read(config.randomize), seed=config.seed)

    if camera is None:
        return machines(load(config.beamline))
    return PastTheEdgeBackend(CameraView(machines(camera.beamline), camera.sensor))


def training_view(config: TrainConfig) -> CameraView | None:
    """With ``--camera-scale`` (>= 1, raytrace backend only): the file's camera and one that many times as
    wide and as high, on the file's beamline; None without it."""
    if config.camera_scale == 1.0:
        return None
    if config.camera_scale < 1.0:
        raise UsageError(f"--camera-scale {config.camera_scale}: a training camera can only be wider (>= 1)")
    if config.backend != "raytrace":
        raise UsageError("--camera-scale needs --backend raytrace (a surrogate has no camera to widen)")
    return CameraView.wider(load(config.beamline), config.camera_scale)


def on_the_real_camera(view: CameraView) -> dict:
    """The environments' options that keep episodes on the real camera of ``view``: starts and targets
    centred on it, its beam-lost penalty (mm)."""
    width, height = view.sensor
    return {"start_window": (width / 2, height / 2), "lost_penalty": -(width + height)}


def option_fields() -> list[tuple[dataclasses.Field, object]]:
    """Every option of ``rl.train`` with its default: TrainConfig's fields, then its agent's (DDPGConfig)."""
    defaults = TrainConfig()
    fields = [(f, getattr(defaults, f.name)) for f in dataclasses.fields(TrainConfig) if f.name != "ddpg"]
    return fields + [(f, getattr(defaults.ddpg, f.name)) for f in dataclasses.fields(DDPGConfig)]


def build_parser() -> cli.Parser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = cli.Parser(prog="python -m rl.train", description=__doc__.split("\n\n")[0])
    parser.add_argument("--resume", metavar="RUN_DIR", help="continue the run in RUN_DIR (its config.json)")
    parser.add_argument(
        "--overwrite", action="store_true", help="start afresh in a run folder that already holds a run (deletes it)"
    )
    cli.add_config_options(parser, option_fields())
    return parser


def check_config(config: TrainConfig, where: str) -> None:
    """Check every option's value as the command line would (a run's config.json may have been edited)."""
    for f, _ in option_fields():
        value = getattr(config.ddpg if f.name in DDPG_FIELDS else config, f.name)
        problem = cli.config_value_problem(f, value)
        if problem:
            raise CheckpointError(f"{where}: {problem}")


def read_run_config(path: Path, run: str) -> TrainConfig:
    """A run's ``config.json`` as a :class:`TrainConfig`, every field known and in range."""
    try:
        saved = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise CheckpointError(f"{path}: not a readable run config ({error})") from None
    return config_from_dict(saved, str(path), run)


def config_from_dict(
    saved, where: str, run: str | None = None, *, ignore_unknown: bool = False, recorded: bool = True
) -> TrainConfig:
    """A saved training configuration (a run's config.json, a checkpoint's ``config``) as a
    :class:`TrainConfig`, every field checked as the command line checks it; ``CheckpointError`` names the
    field. ``ignore_unknown``: skip fields this version does not know (a checkpoint of an older version).
    ``recorded``: ``saved`` is a run's record, where a missing ``ddpg.clip_target`` is a run made before the
    clip, which goes on without it; ``False`` for a new recipe (a sweep's), which gets every default."""
    if not isinstance(saved, dict) or not isinstance(saved.get("ddpg"), dict):
        raise CheckpointError(f"{where}: expected a JSON object with a 'ddpg' object")
    known = {f.name for f in dataclasses.fields(TrainConfig)}
    known_ddpg = {f.name for f in dataclasses.fields(DDPGConfig)}
    unknown = sorted(set(saved) - known) + sorted(f"ddpg.{k}" for k in set(saved["ddpg"]) - known_ddpg)
    if unknown and not ignore_unknown:
        raise CheckpointError(f"{where}: unknown field(s) {', '.join(unknown)}")
    before_clip = {"clip_target": False} if recorded else {}
    ddpg = {**before_clip, **{k: v for k, v in saved["ddpg"].items() if k in known_ddpg}}
    fields = {k: v for k, v in saved.items() if k in known}  # a run made before the clip goes on without it
    config = TrainConfig(**{**fields, "ddpg": DDPGConfig(**ddpg), "run_dir": run or str(saved.get("run_dir", ""))})
    check_config(config, where)
    return config


def parse_args(argv) -> tuple[TrainConfig, bool, bool]:
    args = build_parser().parse_args(argv)
    if args.resume:
        config_path = Path(args.resume) / "config.json"
        if not config_path.is_file():
            raise UsageError(f"--resume {args.resume}: no training run there (no config.json)")
        config = read_run_config(config_path, args.resume)
    else:
        config = TrainConfig()
    for f in dataclasses.fields(TrainConfig):
        if f.name != "ddpg" and getattr(args, f.name, None) is not None:
            setattr(config, f.name, getattr(args, f.name))
    for f in dataclasses.fields(DDPGConfig):
        if getattr(args, f.name) is not None:
            setattr(config.ddpg, f.name, getattr(args, f.name))
    if args.resume and args.overwrite:
        raise UsageError("--resume continues a run and --overwrite deletes it: give one of them")
    if args.resume and args.run_dir and Path(args.run_dir) != Path(args.resume):
        raise UsageError(f"--resume {args.resume} resumes in its own folder; drop --run-dir {args.run_dir}")
    if config.backend == "surrogate" and not config.surrogate:
        raise UsageError("--backend surrogate needs --surrogate CHECKPOINT")
    if config.lr_anneal_from is not None and config.lr_anneal_from >= config.total_steps:
        raise UsageError(f"--lr-anneal-from {config.lr_anneal_from}: must be before --total-steps {config.total_steps}")
    return config, bool(args.resume), bool(args.overwrite)


def main(argv: list[str] | None = None) -> int:
    try:
        config, resume, overwrite = parse_args(argv)
        run_dir = train(config, resume, overwrite)
    except OpticsTwinError as error:
        return error_exit(error)
    except Interrupted as stop:
        print(
            f"interrupted at step {stop.step}: saved a resumable checkpoint; continue with "
            f"python -m rl.train --resume {stop.run_dir}",
            file=sys.stderr,
        )
        return 130
    print(f"run directory: {run_dir} (best.pt, last.pt, metrics.csv, learning_curve.png)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
