"""Hindsight experience replay: a buffer of whole episodes, relabelled with the "future" strategy.

Each stored episode keeps the policy's state part of every observation (``states``, T + 1 rows), the
achieved goals (T + 1 rows, mm), its desired goal, the actions, and whether the beam was lost after
each step. ``sample`` draws transitions uniformly; with probability ``ratio`` (0.8, as the paper's code)
a transition's goal is replaced by the achieved goal of a later step of the same episode, and its
reward and termination are *recomputed from the relabelled goal* with the environment's own
functions. A step that lost the beam keeps its penalty and stays terminal; its achieved goal (zeros,
no spot) is never used as a goal. Truncation (the time limit) is not stored as termination: the
learner bootstraps through it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


class HindsightBuffer:
    """A ring buffer of up to ``capacity`` episodes of at most ``max_steps`` steps."""

    def __init__(self, capacity: int, max_steps: int, state_dim: int, n_actions: int, ratio: float = 0.8):
        self.capacity, self.max_steps, self.ratio = capacity, max_steps, ratio
        self.states = np.zeros((capacity, max_steps + 1, state_dim), np.float32)
        self.achieved = np.zeros((capacity, max_steps + 1, 4), np.float32)
        self.desired = np.zeros((capacity, 4), np.float32)
        self.actions = np.zeros((capacity, max_steps, n_actions), np.float32)
        self.lost = np.zeros((capacity, max_steps), bool)
        self.lengths = np.zeros(capacity, np.int64)
        self.position = 0  # next slot to write
        self.size = 0

    def add_episode(self, states, achieved, desired, actions, lost) -> None:
        """Store one episode: states, achieved (T + 1, .); desired (4,); actions (T, N); lost (T,)."""
        length = len(actions)
        if length == 0:
            return
        i = self.position
        self.states[i, : length + 1] = states
        self.achieved[i, : length + 1] = achieved
        self.desired[i] = desired
        self.actions[i, :length] = actions
        self.lost[i, :length] = lost
        self.lost[i, length:] = False
        self.lengths[i] = length
        self.position = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    @property
    def transitions(self) -> int:
        return int(self.lengths[: self.size].sum())

    def sample(self, batch: int, rng: np.random.Generator, reward_fn: Callable, terminated_fn: Callable) -> dict:
        """A batch of (relabelled) transitions.

        ``reward_fn`` and ``terminated_fn`` are the environment's ``compute_reward`` and
        ``compute_terminated``, called with ``(achieved, desired, {"beam_lost": lost})`` on arrays.
        Returns ``states``, ``goals``, ``actions``, ``rewards``, ``next_states``, ``terminated`` and
        ``relabelled`` (whether the goal was replaced).
        """
        lengths = self.lengths[: self.size]
        episodes = rng.choice(self.size, size=batch, p=lengths / lengths.sum())
        steps = (rng.random(batch) * lengths[episodes]).astype(np.int64)
        goals = self.desired[episodes].copy()
        # a future step's achieved goal is usable unless it is the spot-less state after losing the beam
        last_usable = lengths[episodes] - self.lost[episodes, lengths[episodes] - 1]
        can_relabel = steps + 1 <= last_usable
        relabel = can_relabel & (rng.random(batch) < self.ratio)
        span = np.maximum(last_usable - steps, 1)
        future = steps + 1 + (rng.random(batch) * span).astype(np.int64)
        goals[relabel] = self.achieved[episodes[relabel], future[relabel]]
        next_achieved = self.achieved[episodes, steps + 1]
        info = {"beam_lost": self.lost[episodes, steps]}
        return {
            "states": self.states[episodes, steps],
            "goals": goals,
            "actions": self.actions[episodes, steps],
            "rewards": np.asarray(reward_fn(next_achieved, goals, info), np.float32),
            "next_states": self.states[episodes, steps + 1],
            "terminated": np.asarray(terminated_fn(next_achieved, goals, info), bool),
            "relabelled": relabel,
            "episodes": episodes,
            "steps": steps,
            "future": np.where(relabel, future, -1),
        }

    def state_dict(self) -> dict:
        keys = ("states", "achieved", "desired", "actions", "lost", "lengths")
        return {**{k: getattr(self, k)[: self.size] for k in keys}, "position": self.position, "size": self.size}

    @property
    def nbytes(self) -> int:
        """Bytes of the buffer's arrays at full capacity (what a saved buffer of it can hold)."""
        return sum(getattr(self, k).nbytes for k in self.KEYS[:6])

    KEYS = ("states", "achieved", "desired", "actions", "lost", "lengths", "position", "size")

    def load_state_dict(self, saved: dict) -> None:
        """Restore a saved buffer; ``ValueError`` (naming the field) for one that does not fit this buffer's
        shape or holds values no run writes (a size beyond the capacity, lengths beyond max_steps, NaN)."""
        size, position = np.asarray(saved["size"]), np.asarray(saved["position"])
        for name, value in (("size", size), ("position", position)):
            if value.shape != () or value.dtype.kind not in "iu":
                raise ValueError(f"buffer field {name!r} is not an integer")
        n = int(size)
        if not 0 <= n <= self.capacity or not 0 <= int(position) < max(self.capacity, 1):
            raise ValueError(f"buffer size {n} / position {int(position)} do not fit a capacity of {self.capacity}")
        for key in self.KEYS[:6]:
            array, into = np.asarray(saved[key]), getattr(self, key)
            if array.shape != (n, *into.shape[1:]):
                raise ValueError(f"buffer field {key!r} has shape {array.shape}, expected {(n, *into.shape[1:])}")
            if array.dtype.kind == "f" and not np.isfinite(array).all():
                raise ValueError(f"buffer field {key!r} holds NaN or inf")
        lengths = np.asarray(saved["lengths"])
        if n and (lengths.min() < 1 or lengths.max() > self.max_steps):
            raise ValueError(f"buffer field 'lengths' holds episode lengths outside 1..{self.max_steps}")
        for key in self.KEYS[:6]:
            getattr(self, key)[:n] = saved[key]
        self.position, self.size = int(position), n
