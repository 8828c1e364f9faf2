"""Actors and critic of the paper (section 4), and the running input normaliser they share.

All actors take ``x = [s_t; s_e]`` (current and desired state, optionally with DOF positions) and
return ``(action in [-1, 1]^N, attention weights (N,) or None)``. Hidden layers follow the paper's
public code, ``h = ReLU(W2 ReLU(W1 x + b1) + b2)`` (the paper's equation omits the inner ReLU, which
would make W2 W1 a single linear map).

* :class:`AttentionActor`: ``a = softmax(W3 h + b3) * tanh(W4 h + b4)``; the weights sum to one, so
  the actor spends one unit of movement per step and decides where.
* :class:`NoAttentionActor`, the ablation "w/o att": ``a = tanh(W4 h + b4) / N``, the same budget
  spread evenly.
* :class:`MLPActor`, plain DDPG: ``a = tanh(W4 h + b4)``.
"""

from __future__ import annotations

import torch
from torch import nn


def _hidden(in_dim: int, hidden: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(in_dim, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU())


def _init(module: nn.Module) -> None:
    for layer in module.modules():
        if isinstance(layer, nn.Linear):
            nn.init.xavier_uniform_(layer.weight)
            nn.init.zeros_(layer.bias)


class AttentionActor(nn.Module):
    """The paper's action-attentive actor."""

    def __init__(self, in_dim: int, n_actions: int, hidden: int = 500):
        super().__init__()
        self.body = _hidden(in_dim, hidden)
        self.attention = nn.Linear(hidden, n_actions)
        self.action = nn.Linear(hidden, n_actions)
        _init(self)

    def forward(self, x: torch.Tensor):
        h = self.body(x)
        weights = torch.softmax(self.attention(h), dim=-1)
        return weights * torch.tanh(self.action(h)), weights


class NoAttentionActor(nn.Module):
    """The ablation without attention: a uniform 1/N in place of the learnt weights."""

    def __init__(self, in_dim: int, n_actions: int, hidden: int = 500):
        super().__init__()
        self.body = _hidden(in_dim, hidden)
        self.action = nn.Linear(hidden, n_actions)
        self.n_actions = n_actions
        _init(self)

    def forward(self, x: torch.Tensor):
        return torch.tanh(self.action(self.body(x))) / self.n_actions, None


class MLPActor(nn.Module):
    """Plain DDPG's deterministic actor."""

    def __init__(self, in_dim: int, n_actions: int, hidden: int = 500):
        super().__init__()
        self.body = _hidden(in_dim, hidden)
        self.action = nn.Linear(hidden, n_actions)
        _init(self)

    def forward(self, x: torch.Tensor):
        return torch.tanh(self.action(self.body(x))), None


class Critic(nn.Module):
    """Q(s_t, s_e, a_t): ``[x; a] -> hidden -> hidden -> 1`` with ReLU."""

    def __init__(self, in_dim: int, n_actions: int, hidden: int = 500):
        super().__init__()
        self.body = _hidden(in_dim + n_actions, hidden)
        self.q = nn.Linear(hidden, 1)
        _init(self)

    def forward(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        return self.q(self.body(torch.cat([x, a], dim=-1))).squeeze(-1)


ACTORS = {"attention": AttentionActor, "no-attention": NoAttentionActor, "ddpg": MLPActor}
"""Actor classes by the ``--agent`` names of ``python -m rl.train``."""


class RunningNormaliser(nn.Module):
    """Standardises inputs with a running mean and variance (clipped to +-5 sigma), stored as buffers."""

    count: torch.Tensor  # buffers (registered below), typed for readers and type checkers
    mean: torch.Tensor
    m2: torch.Tensor

    def __init__(self, dim: int, clip: float = 5.0):
        super().__init__()
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))
        self.register_buffer("mean", torch.zeros(dim, dtype=torch.float64))
        self.register_buffer("m2", torch.ones(dim, dtype=torch.float64))
        self.clip = clip

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        x = x.to(self.mean.device, torch.float64).reshape(-1, self.mean.numel())
        n = x.shape[0]
        if n == 0:
            return
        batch_mean = x.mean(0)
        batch_m2 = ((x - batch_mean) ** 2).sum(0)
        total = self.count + n
        delta = batch_mean - self.mean
        self.mean += delta * n / total
        self.m2 += batch_m2 + delta**2 * self.count * n / total
        self.count.copy_(total)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        std = torch.sqrt(self.m2 / self.count.clamp_min(1.0)).clamp_min(1e-6)
        return ((x - self.mean.to(x.dtype)) / std.to(x.dtype)).clamp(-self.clip, self.clip)
