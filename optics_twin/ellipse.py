"""The spot on the detector reduced to the paper's state ``[cx, cy, a, b]`` and its full ellipse.

Second moments as in ISO 11146: the centre is the mean of the hits, and a beam's half-width along an
axis is twice the standard deviation of the hits along it (2 sigma, which is the 1/e^2 radius of a
Gaussian). ``a`` and ``b`` are the half-widths along the detector's own x and y axes, not sorted, as
in the paper's Zemax data; the ellipse (major and minor semi-axes, and the major axis's angle from
detector x) comes from the eigenvalues of the 2 x 2 covariance. All lengths mm, angles degrees.

A configuration with fewer arrived rays than the threshold is *beam lost*: its ``valid`` flag is
False and its numbers are set to zero, never NaN. Gradients flow through everything valid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch


@dataclass
class SpotStats:
    """Per-configuration spot statistics, each ``(B,)`` or ``(B, 4)`` (mm, degrees)."""

    state: torch.Tensor  # (B, 4): cx, cy, a, b
    valid: torch.Tensor  # (B,) bool: enough rays arrived
    major: torch.Tensor  # (B,) semi-axis, mm
    minor: torch.Tensor  # (B,) semi-axis, mm
    angle_deg: torch.Tensor  # (B,) major axis from detector x, degrees in (-90, 90]
    arrived: torch.Tensor  # (B,) number of rays on the detector


def spot_stats(u: torch.Tensor, v: torch.Tensor, arrived: torch.Tensor, min_rays: int) -> SpotStats:
    """Moments of the hits ``u, v`` (B, N) mm where ``arrived`` (B, N) is True.

    ``min_rays``: a configuration with fewer arrivals than this is beam lost.
    """
    w = arrived.to(u.dtype)
    count = w.sum(-1)
    valid = count >= max(int(min_rays), 2)
    safe_count = torch.where(valid, count, torch.ones_like(count))
    cx = (w * u).sum(-1) / safe_count
    cy = (w * v).sum(-1) / safe_count
    du, dv = (u - cx[:, None]) * w, (v - cy[:, None]) * w
    sxx = (du * du).sum(-1) / safe_count
    syy = (dv * dv).sum(-1) / safe_count
    sxy = (du * dv).sum(-1) / safe_count
    a = 2.0 * _safe_sqrt(sxx)
    b = 2.0 * _safe_sqrt(syy)
    half_trace = 0.5 * (sxx + syy)
    radius = _safe_sqrt((0.5 * (sxx - syy)) ** 2 + sxy * sxy)
    major = 2.0 * _safe_sqrt(half_trace + radius)
    minor = 2.0 * _safe_sqrt(half_trace - radius)
    angle = torch.atan2(2.0 * sxy, sxx - syy) * (90.0 / math.pi)
    state = torch.stack([cx, cy, a, b], dim=-1)
    zero = torch.zeros_like(cx)
    return SpotStats(
        state=torch.where(valid[:, None], state, torch.zeros_like(state)),
        valid=valid,
        major=torch.where(valid, major, zero),
        minor=torch.where(valid, minor, zero),
        angle_deg=torch.where(valid, angle, zero),
        arrived=count,
    )


def centred_on(state: torch.Tensor, valid: torch.Tensor, u: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Spot states ``state`` (B, 4) mm with cx, cy replaced by ``(u, v)`` (B,) mm (a chief ray's landing),
    zero where the beam is lost (``valid`` (B,) False), as every lost state is."""
    centre = torch.stack([u, v], -1)
    centre = torch.where(valid[:, None], centre, torch.zeros_like(centre))
    return torch.cat([centre, state[:, 2:]], -1)


def _safe_sqrt(x: torch.Tensor) -> torch.Tensor:
    """sqrt that is 0 with a zero (not infinite or NaN) gradient at and below zero."""
    positive = x > 0
    return torch.sqrt(torch.where(positive, x, torch.ones_like(x))) * positive
