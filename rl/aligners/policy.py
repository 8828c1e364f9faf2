"""A trained agent as an aligner: the deterministic policy of a DDPG checkpoint, no exploration noise."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from rl.env import AlignmentTask


@dataclass(frozen=True)
class PolicyView:
    """What the actor sees besides the target: the spot state (the paper's ``[s_t; s_e]``), optionally
    the motor positions (scaled to [-1, 1] over their ranges) and optionally the moves made since the
    episode began (the same scaling: what a beamline's encoders report relative to where alignment
    started, known even when the absolute positions are not)."""

    observe_dofs: bool = False
    observe_moves: bool = False

    @classmethod
    def of(cls, config: dict) -> PolicyView:
        return cls(bool(config.get("observe_dofs", False)), bool(config.get("observe_moves", False)))

    def state_dim(self, n_dofs: int) -> int:
        return 4 + n_dofs * (int(self.observe_dofs) + int(self.observe_moves))

    def features(self, states: np.ndarray, dofs_normalised: np.ndarray, start_normalised: np.ndarray) -> np.ndarray:
        parts = [states]
        if self.observe_dofs:
            parts.append(dofs_normalised)
        if self.observe_moves:
            parts.append(dofs_normalised - start_normalised)
        return np.concatenate(parts, axis=1).astype(np.float32)

    def input(self, states, dofs_normalised, start_normalised, goals) -> np.ndarray:
        """The actor's input: the features, then the goal."""
        features = self.features(states, dofs_normalised, start_normalised)
        return np.concatenate([features, goals], axis=1).astype(np.float32)


def policy_input(states: np.ndarray, dofs_normalised: np.ndarray, goals: np.ndarray, observe_dofs: bool):
    """The actor's input ``[s_t; (q_t;) s_e]`` (no moves: for callers without an episode start)."""
    return PolicyView(observe_dofs).input(states, dofs_normalised, dofs_normalised, goals)


class PolicyAligner:
    """Moves as the agent's actor says; ``last_attention`` holds the attention weights where it has them."""

    def __init__(self, agent, view: PolicyView | bool = False, name: str = "agent"):
        self.agent, self.name = agent, name
        self.view = view if isinstance(view, PolicyView) else PolicyView(bool(view))
        self.last_attention = None

    def reset(self, task: AlignmentTask, dofs, states, targets) -> None:
        self.task, self.dofs, self.states, self.targets = task, dofs, states, targets
        self.start = task.normalised(dofs)

    def propose(self, active: np.ndarray) -> np.ndarray:
        x = self.view.input(self.states, self.task.normalised(self.dofs), self.start, self.targets)
        with torch.no_grad():
            actions, weights = self.agent.act(x)
        self.last_attention = weights
        return actions

    def observe(self, active, dofs, states, valid) -> None:
        self.dofs[active], self.states[active] = dofs, np.where(valid[:, None], states, 0.0)
