"""Tracer speed: ray-surface interactions per second, and the latency of one state() call.

    python benchmarks/trace_speed.py [--threads 1 2] [--rays N] [--repeats R] [--device cuda] [--compiled]

For system1 and system2, at 1, 64 and 1024 configurations x the default ray count, in float64 and
float32, prints the time per batched trace and the ray-surface interactions per second it amounts
to (configurations x rays x (mirrors + detector) / time), for each torch thread count asked for, on
CPU (and on the GPU with --device cuda where one is available). Configurations are random DOF
vectors inside the YAML's ranges. The median of ``--repeats`` timed calls is reported after one
warm-up call. With ``--compiled``, each row also times :class:`optics_twin.compiled.CompiledStates`
(the same states through ``torch.compile`` with its default batch sizes; the compilation, tens of
seconds per shape, is printed and not timed) and the largest difference between its states
and the eager ones (mm).

``--xray`` times the X-ray beamlines instead: each beside the same beamline with every grazing mirror
replaced by a sphere of its meridional radius (the same rays, batches and elements; only the surface's
solver differs), so the ratio is the cost of the toroid's Newton iterations and of the p-q-theta
quadrics per ray-surface interaction.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
import torch

import optics_twin
from optics_twin.compiled import CompiledStates

BEAMLINES = Path(__file__).resolve().parents[1] / "beamlines"


def timed(fn, repeats: int, device: str) -> float:
    fn()
    times = []
    for _ in range(repeats):
        if device.startswith("cuda"):
            torch.cuda.synchronize()
        start = time.perf_counter()
        fn()
        if device.startswith("cuda"):
            torch.cuda.synchronize()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 64, 1024])
    parser.add_argument("--rays", type=int, default=None, help="default: each YAML's ray count")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--compiled", action="store_true", help="also time the torch.compile path")
    parser.add_argument("--xray", action="store_true", help="the X-ray beamlines beside sphere equivalents")
    return parser


XRAY = ("kb_blop", "kb_synchrotron", "toroid_slope_errors")


def with_spheres(beamline):
    """The beamline with each grazing-incidence mirror a sphere of its meridional radius (mm)."""
    import copy
    import math
    from dataclasses import replace

    from optics_twin.surfaces import Ellipsoid, Sphere, Toroid

    twin = copy.copy(beamline)
    mirrors = []
    for mirror in beamline.mirrors:
        surface = getattr(mirror.surface, "base", mirror.surface)
        if isinstance(surface, Toroid):
            radius = float(surface.R)
        elif isinstance(surface, Ellipsoid):
            p, q, theta = float(surface.p), float(surface.q), math.radians(surface.theta)
            radius = 2 * p * q / ((p + q) * math.sin(theta))
        else:
            mirrors.append(mirror)
            continue
        mirrors.append(replace(mirror, surface=Sphere(radius=radius)))
    twin.mirrors = mirrors
    twin._shape_dofs = []  # the spheres have no benders
    return twin


def xray_speed(args) -> None:
    columns = ("beamline", "threads", "configs", "rays", "ms/call", "interactions/s", "sphere ms", "ratio")
    widths = (20, 7, 7, 6, 9, 15, 10, 6)
    print(" ".join(f"{c:>{w}}" for c, w in zip(columns, widths, strict=True)))
    for threads in args.threads:
        torch.set_num_threads(threads)
        for name in XRAY:
            beamline = optics_twin.load(BEAMLINES / f"{name}.yaml")
            spheres = with_spheres(beamline)
            n_rays = args.rays or beamline.n_rays
            surfaces = len(beamline.mirrors) + 1
            low, high = beamline.dof_bounds
            for batch in args.batches:
                dofs = torch.as_tensor(np.random.default_rng(0).uniform(low, high, (batch, len(low))))
                repeats = args.repeats if batch < 1024 else max(2, args.repeats // 2)
                with torch.no_grad():
                    seconds = timed(lambda b=beamline, d=dofs, n=n_rays: b.trace(d, n_rays=n), repeats, "cpu")
                    sphere = timed(lambda b=spheres, d=dofs, n=n_rays: b.trace(d, n_rays=n), repeats, "cpu")
                cells = (
                    name,
                    threads,
                    batch,
                    n_rays,
                    f"{1e3 * seconds:.2f}",
                    f"{batch * n_rays * surfaces / seconds:.3e}",
                    f"{1e3 * sphere:.2f}",
                    f"{seconds / sphere:.2f}",
                )
                print(" ".join(f"{c:>{w}}" for c, w in zip(cells, widths, strict=True)))


def main(argv=None) -> None:
    args = build_parser().parse_args(argv)

    print(f"torch {torch.__version__}, device {args.device}, {torch.get_num_threads()} threads by default")
    if args.xray:
        xray_speed(args)
        return
    columns = ("beamline", "threads", "dtype", "configs", "rays", "ms/call", "interactions/s")
    widths = (8, 7, 7, 7, 6, 9, 15)
    if args.compiled:
        columns += ("compiled ms", "compiled /s", "speed-up", "max diff mm", "compile s")
        widths += (11, 12, 8, 11, 9)
    print(" ".join(f"{c:>{w}}" for c, w in zip(columns, widths, strict=True)))
    for threads in args.threads:
        torch.set_num_threads(threads)
        for name in ("system1", "system2"):
            beamline = optics_twin.load(BEAMLINES / f"{name}.yaml")
            n_rays = args.rays or beamline.n_rays
            surfaces = len(beamline.mirrors) + 1
            low, high = beamline.dof_bounds
            for dtype in (torch.float64, torch.float32):
                for batch in args.batches:
                    dofs = torch.as_tensor(
                        np.random.default_rng(0).uniform(low, high, (batch, len(low))), dtype=dtype, device=args.device
                    )

                    def call(bl=beamline, d=dofs, n=n_rays, dt=dtype):
                        return bl.state(d, n_rays=n, dtype=dt, device=args.device)

                    with torch.no_grad():
                        seconds = timed(call, args.repeats if batch < 1024 else max(2, args.repeats // 2), args.device)
                    rate = batch * n_rays * surfaces / seconds
                    extra = ()
                    if args.compiled:  # default batch sizes: what a user gets
                        fast = CompiledStates(beamline, n_rays=n_rays, dtype=dtype, device=args.device)
                        start = time.perf_counter()
                        compiled_states, _ = fast(dofs)
                        compile_seconds = time.perf_counter() - start
                        eager_states, _ = beamline.state(dofs, n_rays=n_rays, dtype=dtype, device=args.device)
                        diff = float((compiled_states - eager_states).abs().max())
                        fast_seconds = timed(lambda f=fast, d=dofs: f(d), args.repeats, args.device)
                        extra = (
                            f"{1e3 * fast_seconds:.3f}",
                            f"{batch * n_rays * surfaces / fast_seconds:.3e}",
                            f"{seconds / fast_seconds:.1f}x",
                            f"{diff:.1e}",
                            f"{compile_seconds:.0f}",
                        )
                    cells = (
                        name,
                        threads,
                        str(dtype).removeprefix("torch."),
                        batch,
                        n_rays,
                        f"{1e3 * seconds:.2f}",
                        f"{rate:.3e}",
                        *extra,
                    )
                    print(" ".join(f"{c:>{w}}" for c, w in zip(cells, widths, strict=True)))


if __name__ == "__main__":
    main()
