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
        lo, hi: (B, N) limits (mm) between which the root is sought: Newton's steps that would leave them
            become bisections, and every evaluation narrows them (the ray is above the surface before the
            root and below after it). A ray that converges nowhere within them, or not onto f = 0, has
            missed.
    Returns:
        ``(t, hit)``: t is differentiable in ``p``, ``d`` and whatever ``sag_grad`` depends on (when
        autograd is recording); where ``hit`` is False, t is a finite placeholder.
    """
    with torch.no_grad():
        pd, dd = p.detach(), d.detach()
        lo, hi = lo.detach().clone(), hi.detach().clone()
        t = torch.minimum(torch.maximum(guess.detach(), lo), hi)
        done = torch.zeros_like(t, dtype=torch.bool)
        f = torch.zeros_like(t)
        slope = torch.ones_like(t)
        defined = torch.ones_like(done)
        for _ in range(MAX_ITERATIONS):
            f_now, df, defined_now = _height(pd, dd, t, sag_grad)
            f = torch.where(done, f, f_now)
            slope = torch.where(done, slope, df)
            defined = torch.where(done, defined, defined_now)
            above = f_now > 0
            lo = torch.where(above & ~done, t, lo)
            hi = torch.where(~above & ~done, t, hi)
            usable = df.abs() > 1e-300
            newton = t - f_now / torch.where(usable, df, torch.ones_like(df))
            inside = (newton >= lo) & (newton <= hi) & usable
            t_next = torch.where(inside, newton, 0.5 * (lo + hi))
            t_next = torch.where(f_now == 0, t, t_next)
            converged = (t_next - t).abs() <= TOLERANCE
            t = torch.where(done, t, t_next)
            done = done | converged
            if bool(done.all()):
                break
        # a converged step is Newton's from a point where f was |f'| * step from zero; bisection that
        # closed on a limit without a sign change leaves f far from zero there
        hit = done & defined & (f.abs() <= 4.0 * TOLERANCE * slope.abs() + 1e-15)
        t = torch.where(hit, t, torch.zeros_like(t))
    if not (torch.is_grad_enabled() and (p.requires_grad or d.requires_grad or _depends_on_grad(sag_grad))):
        return t, hit
    # one Newton step with autograd from the root: its value is the root, its gradient the implicit one
    f, df, _ = _height(p, d, t, sag_grad)
    df = df.detach()
    safe_df = torch.where(hit & (df.abs() > 1e-300), df, torch.ones_like(df))
    return torch.where(hit, t - f / safe_df, t), hit


def _depends_on_grad(sag_grad: SagFunction) -> bool:
    """Whether the surface's numbers (a bound method's surface) carry autograd graphs."""
    owner = getattr(sag_grad, "__self__", None)
    values = vars(owner).values() if owner is not None else ()
    return any(isinstance(v, torch.Tensor) and v.requires_grad for v in _leaves(values))


def _leaves(values):
    for v in values:
        if isinstance(v, torch.Tensor):
            yield v
        elif hasattr(v, "__dataclass_fields__"):
            yield from _leaves(vars(v).values())
