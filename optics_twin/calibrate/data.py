"""The seeded split of measured samples into the part a calibration fits and the part it is judged on."""

from __future__ import annotations

import numpy as np

from optics_twin.errors import UsageError
from optics_twin.reference import MIN_SAMPLES


def split(
    n: int, holdout: float, seed: int, max_samples: int | None = None, rows: tuple[int, int] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Seeded (training, held-out) indices: a fraction ``holdout`` is held out; ``max_samples`` caps training.
    ``rows``: ``(start, stop)``, only those rows of the ``n`` (one batch of measurements), split alike."""
    if not 0.0 <= holdout < 1.0:
        raise UsageError(f"--holdout {holdout}: must be in [0, 1)")
    start, stop = rows if rows is not None else (0, n)
    if not 0 <= start < stop <= n:
        raise UsageError(f"--rows {start}:{stop}: not a range of rows of a dataset of {n}")
    order = start + np.random.default_rng(seed).permutation(stop - start)
    n = stop - start
    n_hold = int(round(holdout * n))
    held, train = order[:n_hold], order[n_hold:]
    if max_samples is not None:
        if max_samples < MIN_SAMPLES:
            raise UsageError(f"--max-samples {max_samples}: need at least {MIN_SAMPLES}")
        train = train[:max_samples]
    return train, held
