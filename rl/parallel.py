"""Cells of a table computed in parallel as Ray tasks, or one after the other: the same results either way.

``map_cells(fn, cells, workers, address)`` returns ``[fn(*cell) for cell in cells]`` in order. With
``workers`` > 1 or an ``address`` it runs each cell as a Ray task of one CPU (a local Ray of ``workers``
CPUs, or the cluster at ``address``); without Ray installed (the ``[scale]`` extra) it says so once and
runs them serially. ``fn`` must rebuild what it needs from plain, picklable arguments (file paths,
numbers, arrays), so a cell gives the same numbers in a worker as here.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence

from tqdm import tqdm

from optics_twin.extras import installed


def ray_available(workers: int | None, address: str | None) -> bool:
    """Whether cells should go to Ray: asked for (``workers`` > 1 or an ``address``) and Ray installed
    (if not, one line on stderr says so and they run serially)."""
    if not ((workers or 1) > 1 or address):
        return False
    if not installed("ray"):
        print("Ray is not installed (pip install -e '.[scale]'): the cells run one after the other", file=sys.stderr)
        return False
    return True


def map_cells(fn: Callable, cells: Sequence[tuple], workers: int | None = None, address: str | None = None) -> list:
    """``[fn(*cell) for cell in cells]``, on Ray where asked (see the module docstring)."""
    if not ray_available(workers, address):
        return [fn(*cell) for cell in cells]
    import ray

    if address:
        ray.init(address=address, log_to_driver=False)
    else:
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    try:
        remote = ray.remote(num_cpus=1)(_one_thread(fn))
        refs = [remote.remote(*cell) for cell in cells]
        order = {ref: i for i, ref in enumerate(refs)}
        results: list = [None] * len(refs)
        pending = list(refs)
        with tqdm(total=len(refs), desc="cells", unit="cell") as progress:  # long work shows its progress
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    results[order[ref]] = ray.get(ref)
                progress.update(len(done))
        return results
    finally:
        ray.shutdown()


def _one_thread(fn: Callable) -> Callable:
    def call(*args):
        import torch

        os.environ["OMP_NUM_THREADS"] = "1"
        torch.set_num_threads(1)  # two threads per core spin at OpenMP barriers (docs/performance.md)
        return fn(*args)

    return call
