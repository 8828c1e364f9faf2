"""DDPG (Lillicrap et al. 2016) for goal-conditioned inputs, with the actor chosen by name.

Inputs are ``x = [s_t; s_e]`` (the policy's state part and the desired goal), standardised by a
running normaliser. With ``goal_error`` the networks also see the error the agent has to remove,
``e = s_e - spot(s_t)`` (mm), and ``tanh(e / goal_error_scale)``: the paper's input makes the network
subtract two standardised numbers whose spread is the detector (+-10 mm on system2) to find an error
of a few hundredths of a mm; the second copy resolves errors near eps that the first spreads thin.

The critic learns ``Q(x, a)`` towards ``r + gamma (1 - terminated) Q'(x', mu'(x'))``:
only termination (goal reached or beam lost) stops bootstrapping; truncation at the time limit does
not (the paper's code merged the two). The targets are clipped at 0, the largest return there can
be (every reward is minus a WMAE or the beam-lost penalty): without it the critic's estimate rose
above 0 and the policy collapsed past ~100k transitions (docs/performance.md). Target networks
follow with soft updates of rate ``tau``. Exploration adds Gaussian noise of standard deviation
``sigma`` to the actor's action, clipped to [-1, 1].
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from optics_twin import cli
from optics_twin.cli import option
from rl.agents.networks import ACTORS, Critic, RunningNormaliser


@dataclass
class DDPGConfig:
    """Hyper-parameters, each declared once with its help (``rl.train``'s options); defaults are the paper's code's."""

    hidden: int = option("hidden units per layer", cli.int_range(1, 8192), default=500)
    actor_lr: float = option("actor learning rate", cli.float_range(0, 1, low_open=True), default=3e-4)
    critic_lr: float = option("critic learning rate", cli.float_range(0, 1, low_open=True), default=3e-4)
    gamma: float = option("discount factor", cli.probability, default=0.98)
    tau: float = option("soft target update rate", cli.probability, default=0.005)
    sigma: float = option("exploration noise, standard deviation of the action", cli.float_range(0, 10), default=0.1)
    batch_size: int = option("transitions per gradient update", cli.int_range(1, 65536), default=256)
    # Every reward is minus a WMAE or the beam-lost penalty, so no return exceeds 0: a TD target above it
    # is an overestimate, and without the clip the critic's grew without bound past ~100k transitions
    # (docs/performance.md). OpenAI's HER clips its targets the same way.
    clip_target: bool = option(
        "clip the critic's TD targets at 0, the most any return can be (rewards are never positive)", default=True
    )
    goal_error: bool = option(
        "give actor and critic the goal error s_e - spot and tanh of it over --goal-error-scale", default=False
    )
    goal_error_scale: float = option(
        "scale of the fine copy of the goal error, mm (with --goal-error)",
        cli.float_range(0, 1000, low_open=True),
        default=0.1,
    )


def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """``target <- (1 - tau) target + tau source``, all parameters in one fused call."""
    with torch.no_grad():
        torch._foreach_lerp_(list(target.parameters()), list(source.parameters()), tau)


class DDPG:
    """Actor, critic, their targets and optimisers, and the input normaliser."""

    def __init__(self, agent: str, in_dim: int, n_actions: int, config: DDPGConfig, device="cpu"):
        if agent not in ACTORS:
            raise ValueError(f"unknown agent {agent!r}; expected one of {', '.join(ACTORS)}")
        self.agent, self.config, self.device = agent, config, torch.device(device)
        self.in_dim = in_dim  # of x = [s_t; s_e], before the goal error is appended
        in_dim += 8 if config.goal_error else 0
        self.actor = ACTORS[agent](in_dim, n_actions, config.hidden).to(self.device)
        self.critic = Critic(in_dim, n_actions, config.hidden).to(self.device)
        self.target_actor = copy.deepcopy(self.actor)
        self.target_critic = copy.deepcopy(self.critic)
        self.normaliser = RunningNormaliser(in_dim).to(self.device)
        # foreach: one fused kernel per step over all parameters instead of a loop of small ones
        self.actor_optimiser = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr, foreach=True)
        self.critic_optimiser = torch.optim.Adam(self.critic.parameters(), lr=config.critic_lr, foreach=True)
        self.n_actions = n_actions

    def _tensor(self, x) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x), dtype=torch.float32, device=self.device)

    def inputs(self, states, goals=None) -> torch.Tensor:
        """The networks' input (before the normaliser) for ``x = [s_t; s_e]``, or for the policy's state
        part and the goals given apart: ``x``, with the goal error appended when ``goal_error`` is on.
        The spot is the first four columns of ``s_t``, the goal the last four of ``x``."""
        x = self._tensor(states if goals is None else np.concatenate([states, goals], 1))
        if not self.config.goal_error:
            return x
        error = x[:, -4:] - x[:, :4]
        return torch.cat([x, error, torch.tanh(error / self.config.goal_error_scale)], dim=1)

    @torch.no_grad()
    def act(self, x, rng: np.random.Generator | None = None, noise: bool = False):
        """Actions (n, N) in [-1, 1] for inputs (n, in_dim), and attention weights (n, N) or None."""
        action, weights = self.actor(self.normaliser(self.inputs(x)))
        action = action.cpu().numpy()
        if noise:
            if rng is None:
                raise ValueError("act(noise=True) needs a seeded rng: every random thing takes a seed")
            action = np.clip(action + self.config.sigma * rng.standard_normal(action.shape), -1.0, 1.0)
        return action.astype(np.float32), None if weights is None else weights.cpu().numpy()

    @torch.no_grad()
    def td_target(self, batch: dict) -> torch.Tensor:
        """``r + gamma (1 - terminated) Q'(x', mu'(x'))``: truncated steps (not terminated) bootstrap; with
        ``clip_target``, at most 0 (the largest return of rewards that are never positive)."""
        x_next = self.normaliser(self.inputs(batch["next_states"], batch["goals"]))
        not_terminal = 1.0 - self._tensor(batch["terminated"].astype(np.float32))
        next_q = self.target_critic(x_next, self.target_actor(x_next)[0])
        target = self._tensor(batch["rewards"]) + self.config.gamma * not_terminal * next_q
        return target.clamp(max=0.0) if self.config.clip_target else target

    def update(self, batch: dict, with_info: bool = True, inputs: torch.Tensor | None = None) -> dict:
        """One gradient step of critic and actor on a sampled batch, then soft target updates.

        The critic's weights are frozen while the actor's loss is differentiated (their gradients would
        be thrown away: about a sixth of the update's arithmetic). ``with_info=False`` skips copying the
        losses back to Python (a device synchronisation) when nobody logs them. ``inputs``: the batch's
        ``self.inputs(states, goals)`` where the caller has built them already (for the normaliser).
        """
        x = self.normaliser(self.inputs(batch["states"], batch["goals"]) if inputs is None else inputs)
        actions = self._tensor(batch["actions"])
        target = self.td_target(batch)
        critic_loss = nn.functional.mse_loss(self.critic(x, actions), target)
        self.critic_optimiser.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optimiser.step()
        self.critic.requires_grad_(False)
        actor_loss = -self.critic(x, self.actor(x)[0]).mean()
        self.actor_optimiser.zero_grad(set_to_none=True)
        actor_loss.backward()
        self.actor_optimiser.step()
        self.critic.requires_grad_(True)
        soft_update(self.target_actor, self.actor, self.config.tau)
        soft_update(self.target_critic, self.critic, self.config.tau)
        if not with_info:
            return {}
        return {"critic_loss": critic_loss.item(), "actor_loss": actor_loss.item(), "q": target.mean().item()}

    def scale_learning_rates(self, factor: float) -> None:
        """Set both optimisers' learning rates to ``factor`` times the configured ``actor_lr`` / ``critic_lr``."""
        for optimiser, lr in (
            (self.actor_optimiser, self.config.actor_lr),
            (self.critic_optimiser, self.config.critic_lr),
        ):
            for group in optimiser.param_groups:
                group["lr"] = lr * factor

    PARTS = ("actor", "critic", "target_actor", "target_critic", "normaliser", "actor_optimiser", "critic_optimiser")
    POLICY = ("actor", "normaliser")  # what acting needs: a policy-only export holds these alone

    def state_dict(self) -> dict:
        return {name: getattr(self, name).state_dict() for name in self.PARTS}

    def load_state_dict(self, saved: dict) -> None:
        """Load the parts a checkpoint holds: at least the policy's (actor, normaliser), none but :attr:`PARTS`
        (``ValueError`` otherwise: a partial file would leave freshly initialised networks acting)."""
        unknown = sorted(set(saved) - set(self.PARTS))
        missing = [name for name in self.POLICY if name not in saved]
        if unknown or missing:
            raise ValueError(f"agent parts: missing {missing}, unknown {unknown}")
        for name, value in saved.items():
            getattr(self, name).load_state_dict(value)
