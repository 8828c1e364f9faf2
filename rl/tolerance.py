"""Success criteria a scientist can state: a tolerance on each quantity of the spot.

The paper's criterion is one number, WMAE <= epsilon (mm), whatever the spot's size: on a 6 um tall
X-ray focus, 0.05 mm lets the centre sit 90 um off. A :class:`Tolerance` bounds each of ``cx``, ``cy``,
``a`` and ``b`` on its own, in mm (``cx=0.002``) or as a fraction of the target's size (``a=10%``: a
tenth of the target's a; for a centre, of the target's semi-axis along it). A spot is within tolerance
when every bounded quantity is; quantities not named are not judged. Wherever a tolerance is given it
is required beside epsilon (set epsilon large to judge by the tolerance alone); the paper's tables
keep epsilon alone.

Text form (the ``--tolerance`` option): ``cx=0.002,cy=0.002,a=10%,b=10%``; ``centre`` sets cx and cy,
``size`` sets a and b (``centre=2um`` is not accepted: mm, or a percentage).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from optics_twin.errors import UsageError

NAMES = ("cx", "cy", "a", "b")
_GROUPS = {"centre": ("cx", "cy"), "center": ("cx", "cy"), "size": ("a", "b")}
_SIZE_OF = (2, 3, 2, 3)  # the target semi-axis a relative tolerance of each quantity is a fraction of


@dataclass(frozen=True)
class Tolerance:
    """Per-quantity bounds: ``value[i]`` mm, or a fraction of the target's size where ``relative[i]``;
    ``inf`` where the quantity is not judged."""

    value: tuple[float, float, float, float]
    relative: tuple[bool, bool, bool, bool] = (False, False, False, False)

    @classmethod
    def parse(cls, text: str) -> Tolerance:
        """From ``cx=0.002,a=10%,...`` (mm, or % of the target's size); ``UsageError`` says what is wrong."""
        value, relative = [math.inf] * 4, [False] * 4
        for part in (p.strip() for p in text.split(",") if p.strip()):
            name, _, number = part.partition("=")
            name = name.strip().lower()
            keys = _GROUPS.get(name, (name,))
            if not all(k in NAMES for k in keys) or not number:
                raise UsageError(
                    f"--tolerance {text!r}: {part!r} is not NAME=VALUE with NAME one of cx, cy, a, b, centre, size"
                )
            fraction = number.strip().endswith("%")
            try:
                amount = float(number.strip().removesuffix("%"))
            except ValueError:
                raise UsageError(f"--tolerance {text!r}: {number!r} is not a number of mm or a percentage") from None
            if not (math.isfinite(amount) and amount > 0):
                raise UsageError(f"--tolerance {text!r}: {part!r} must be a positive number")
            for key in keys:
                i = NAMES.index(key)
                value[i], relative[i] = (amount / 100 if fraction else amount), fraction
        if all(math.isinf(v) for v in value):
            raise UsageError(f"--tolerance {text!r}: name at least one of cx, cy, a, b")
        return cls(tuple(value), tuple(relative))  # type: ignore[arg-type]

    def limits(self, targets: np.ndarray) -> np.ndarray:
        """The bounds (n, 4) in mm for targets (n, 4) mm."""
        targets = np.atleast_2d(np.asarray(targets, float))
        value, relative = np.asarray(self.value), np.asarray(self.relative)
        sizes = np.abs(targets[:, list(_SIZE_OF)])
        return np.where(relative[None], value[None] * sizes, value[None])

    def within(self, states: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """(n,) bool: every bounded quantity of states (n, 4) is within its bound of targets (n, 4), mm."""
        states, targets = np.atleast_2d(states), np.atleast_2d(targets)
        return (np.abs(states - targets) <= self.limits(targets)).all(axis=-1)

    def misses(self, state: np.ndarray, target: np.ndarray) -> str:
        """What is out of tolerance in one reading, in words: ``"cy off by 0.0031 mm (allowed 0.002)"``."""
        limits = self.limits(target)[0]
        errors = np.abs(np.asarray(state, float) - np.asarray(target, float))
        out = [
            f"{name} off by {errors[i]:.4g} mm (allowed {limits[i]:.4g})"
            for i, name in enumerate(NAMES)
            if errors[i] > limits[i]
        ]
        return "; ".join(out) if out else "every quantity within tolerance"

    def describe(self) -> str:
        parts = [
            f"{name} {100 * v:g} % of the target's size" if r else f"{name} {v:g} mm"
            for name, v, r in zip(NAMES, self.value, self.relative, strict=True)
            if math.isfinite(v)
        ]
        return ", ".join(parts)
