"""What float32 costs: each beamline traced in float32 and in float64 at its nominal DOFs.

Prints, per beamline, the rays that arrive in each precision, the largest difference of a ray's hit on
the detector (mm) and of the spot state ``[cx, cy, a, b]`` (mm), beside the spot's size. The twin refuses
float32 for beamlines with grazing-incidence surfaces (``Beamline.check_dtype``); this script traces them
below that check to measure why. Run: ``python -m benchmarks.precision [BEAMLINE ...]``.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import torch

import optics_twin
from optics_twin.ellipse import spot_stats
from optics_twin.tracer import trace

DEFAULT = [
    "beamlines/system1.yaml",
    "beamlines/system2.yaml",
    "beamlines/kb_blop.yaml",
    "beamlines/kb_synchrotron.yaml",
    "beamlines/toroid_slope_errors.yaml",
]


def traced(beamline, dtype):
    origins, directions = beamline.rays(dtype=dtype)
    mirror_poses, detector_pose = beamline.poses(dtype=dtype)
    result = trace(beamline.mirrors, beamline.detector, origins, directions, mirror_poses, detector_pose)
    stats = spot_stats(result.u, result.v, result.arrived, beamline.min_arrived(origins.shape[-1]))
    return result, stats.state[0].double().numpy()


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("beamlines", nargs="*", default=DEFAULT)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    print(f"{'beamline':>22} {'arrived 64/32':>15} {'hit diff (mm)':>14} {'state diff (mm)':>16} {'a, b (mm)':>20}")
    for path in args.beamlines:
        beamline = optics_twin.load(path)
        r64, s64 = traced(beamline, torch.float64)
        r32, s32 = traced(beamline, torch.float32)
        both = r64.arrived & r32.arrived
        hit = (torch.hypot(r64.u - r32.u.double(), r64.v - r32.v.double()))[both].max().item() if both.any() else np.nan
        arrived = f"{int(r64.arrived.sum())}/{int(r32.arrived.sum())}"
        size = f"{s64[2]:.4g}, {s64[3]:.4g}"
        print(f"{beamline.name:>22} {arrived:>15} {hit:>14.2e} {np.abs(s64 - s32).max():>16.2e} {size:>20}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
