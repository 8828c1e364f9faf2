"""A trained agent as an aligner: the deterministic policy of a DDPG checkpoint, no exploration noise."""

from __future__ import annotations

import numpy as np
import torch

from rl.env import AlignmentTask


def policy_input(states: np.ndarray, dofs_normalised: np.ndarray, goals: np.ndarray, observe_dofs: bool):
    """The actor's input ``[s_t; (q_t;) s_e]`` from batches of states, scaled DOF positions and goals."""
    parts = [states, dofs_normalised, goals] if observe_dofs else [states, goals]
    return np.concatenate(parts, axis=1).astype(np.float32)


class PolicyAligner:
    """Moves as the agent's actor says; ``last_attention`` holds the attention weights where it has them."""

    def __init__(self, agent, observe_dofs: bool = False, name: str = "agent"):
        self.agent, self.observe_dofs, self.name = agent, observe_dofs, name
        self.last_attention = None

    def reset(self, task: AlignmentTask, dofs, states, targets) -> None:
        self.task, self.dofs, self.states, self.targets = task, dofs, states, targets

    def propose(self, active: np.ndarray) -> np.ndarray:
        x = policy_input(self.states, self.task.normalised(self.dofs), self.targets, self.observe_dofs)
        with torch.no_grad():
            actions, weights = self.agent.act(x)
        self.last_attention = weights
        return actions

    def observe(self, active, dofs, states, valid) -> None:
        self.dofs[active], self.states[active] = dofs, np.where(valid[:, None], states, 0.0)
