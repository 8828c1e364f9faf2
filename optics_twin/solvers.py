"""Where a ray meets a surface given by its height, ``z = sag(x, y)``: safeguarded Newton on the ray.

Surfaces with no closed-form intersection (the torus, a quartic; any surface carrying a measured height
error) are solved here. Along a ray ``p + t d`` the height above the surface is
``f(t) = p_z + t d_z - sag(p_x + t d_x, p_y + t d_y)``: positive on the reflective side, negative behind.
Given a bracket ``[lo, hi]`` with ``f(lo) > 0 >= f(hi)`` and a first guess, Newton's steps are taken
while they stay inside the bracket, which shrinks with every evaluation, and a step that would leave it
is replaced by bisection (Numerical Recipes' ``rtsafe``). A ray without a bracket, or whose root lies
where the surface is not defined, has missed: it is lost, never NaN.

Gradients come from the implicit function theorem, not from unrolling the iterations: the iterations
run without autograd, and one more Newton step from the converged root, ``t - f(t) / f'(t)`` with
``f'`` held constant, carries ``dt/dq = -(df/dq) / f'`` for every number ``q`` that ``f`` depends on
(ray, pose, shape) while leaving the root's value unchanged (``f(t)`` is zero to rounding there).
Lengths are mm.
"""

from __future__ import annotations

from collections.abc import Callable

import torch

SagFunction = Callable[[torch.Tensor, torch.Tensor], tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]]
"""``sag_grad(x, y) -> (sag, dsag/dx, dsag/dy, defined)``, each (B, N) in mm and mm/mm."""

TOLERANCE = 1e-11  # mm: the last Newton step's length at which a root counts as found
MAX_ITERATIONS = 60  # enough for bisection from a 1 m bracket to 1e-11 mm; Newton needs 2-4


def _height(p: torch.Tensor, d: torch.Tensor, t: torch.Tensor, sag_grad: SagFunction):
    """f(t), f'(t) and whether the surface is defined there, along rays p + t d (p, d: (B, 3, N))."""
    x = p[:, 0] + t * d[:, 0]
    y = p[:, 1] + t * d[:, 1]
    z = p[:, 2] + t * d[:, 2]
    sag, gx, gy, defined = sag_grad(x, y)
    return z - sag, d[:, 2] - gx * d[:, 0] - gy * d[:, 1], defined


def bracket_above(
    p: torch.Tensor, d: torch.Tensor, sag_grad: SagFunction, start: torch.Tensor, floor: torch.Tensor
) -> torch.Tensor:
    """A distance ``lo`` <= ``start`` (B, N) at which the ray is above the surface: stepping back from
    ``start`` by 1 um, then 8x further each time, never below ``floor`` (where the ray is highest above the
    surface's osculating quadric: beyond it lies the surface's continuation, met from behind). Where no
    such point is found, ``lo`` is returned anyway and :func:`ray_surface_root` reports a miss."""
    with torch.no_grad():
        pd, dd, start = p.detach(), d.detach(), start.detach()
        step = 1e-3 + 1e-3 * start.abs()
        lo = torch.maximum(start - step, floor)
        for _ in range(12):
            f, _, defined = _height(pd, dd, lo, sag_grad)
            found = (f > 0) & defined
            if bool(found.all()):
                break
            step = step * 8.0
            lo = torch.where(found, lo, torch.maximum(start - step, floor))
        return lo


def ray_surface_root(
    p: torch.Tensor,
    d: torch.Tensor,
    sag_grad: SagFunction,
    guess: torch.Tensor,
    lo: torch.Tensor,
    hi: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Distance ``t`` (B, N) along ``d`` from ``p`` (B, 3, N) to the surface ``z = sag(x, y)``, and a hit mask.

    Args:
        guess: (B, N) first estimate of t (mm), e.g. the osculating quadric's hit.
        lo, hi: (B, N) the bracket (mm): the ray must be above the surface at ``lo`` and on or below it at
            ``hi``; a ray for which that is not so has no root there and is reported as a miss.
    Returns:
        ``(t, hit)``: t is differentiable in ``p``, ``d`` and whatever ``sag_grad`` depends on; where
        ``hit`` is False, t is a finite placeholder.
    """
    with torch.no_grad():
        pd, dd = p.detach(), d.detach()
        lo, hi = lo.detach().clone(), hi.detach().clone()
        f_lo, _, def_lo = _height(pd, dd, lo, sag_grad)
        f_hi, _, def_hi = _height(pd, dd, hi, sag_grad)
        bracketed = (f_lo > 0) & (f_hi <= 0) & def_lo & def_hi
        t = torch.where(bracketed & (guess > lo) & (guess < hi), guess.detach(), 0.5 * (lo + hi))
        done = ~bracketed
        for _ in range(MAX_ITERATIONS):
            f, df, _ = _height(pd, dd, t, sag_grad)
            above = f > 0
            lo = torch.where(above & ~done, t, lo)
            hi = torch.where(~above & ~done, t, hi)
            usable = df.abs() > 1e-300
            newton = t - f / torch.where(usable, df, torch.ones_like(df))
            inside = (newton >= lo) & (newton <= hi) & usable
            t_next = torch.where(inside, newton, 0.5 * (lo + hi))
            t_next = torch.where(f == 0, t, t_next)
            step = (t_next - t).abs()
            t = torch.where(done, t, t_next)
            done = done | (step <= TOLERANCE)
            if bool(done.all()):
                break
        _, _, defined = _height(pd, dd, t, sag_grad)
        hit = bracketed & done & defined
        t = torch.where(hit, t, torch.zeros_like(t))
    # one Newton step with autograd from the root: its value is the root, its gradient the implicit one
    f, df, _ = _height(p, d, t, sag_grad)
    df = df.detach()
    safe_df = torch.where(hit & (df.abs() > 1e-300), df, torch.ones_like(df))
    return torch.where(hit, t - f / safe_df, t), hit
