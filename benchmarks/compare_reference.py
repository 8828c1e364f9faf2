"""Compare a beamline's twin with the paper's Zemax samples: state statistics and centre sensitivities.

    python benchmarks/compare_reference.py beamlines/system1.yaml data/reference/system1_zemax.npz
    python benchmarks/compare_reference.py beamlines/system2.yaml data/reference/system2_zemax.npz \
        --convention absolute

Draws random DOF vectors uniformly inside the YAML's ranges (seeded), traces them, and prints beside
the reference data: the spread of each state component (mm) over beam-arrived samples, the fraction
with the beam lost, and the slope of a least-squares plane of cx and cy in every DOF (mm per mm, mm
per degree), fitted the same way to both. Without the reference file it prints the twin's side only;
a reference file that is given but missing is an error (exit 2).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import optics_twin
from optics_twin.reference import load_dataset


def linear_slopes(dofs: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, float]:
    """Slopes of the least-squares plane ``values ~ dofs`` and its R^2."""
    x = np.column_stack([dofs - dofs.mean(0), np.ones(len(dofs))])
    coef, *_ = np.linalg.lstsq(x, values, rcond=None)
    r2 = 1.0 - np.mean((x @ coef - values) ** 2) / np.var(values)
    return coef[:-1], float(r2)


def summary(states: np.ndarray, valid: np.ndarray) -> list[str]:
    s = states[valid]
    rows = [f"  lost {100 * (1 - valid.mean()):5.1f} %   n = {len(states)}"]
    for k, name in enumerate(["cx", "cy", "a", "b"]):
        rows.append(
            f"  {name:>2}: mean {s[:, k].mean():+8.4f}  std {s[:, k].std():7.4f}  "
            f"min {s[:, k].min():+8.4f}  max {s[:, k].max():+8.4f}"
        )
    rows.append(f"  a > b in {100 * np.mean(s[:, 2] > s[:, 3]):.0f} % of samples")
    return rows


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("beamline")
    parser.add_argument("reference", nargs="?")
    parser.add_argument("--convention", default="offsets", choices=["offsets", "absolute"])
    parser.add_argument("--samples", type=int, default=4000)
    parser.add_argument("--seed", type=int, default=0)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.reference and not Path(args.reference).is_file():
        print(f"error: {args.reference}: no such reference file", file=sys.stderr)
        return 2

    beamline = optics_twin.load(args.beamline)
    low, high = beamline.dof_bounds
    dofs = np.random.default_rng(args.seed).uniform(low, high, size=(args.samples, len(low)))
    states, valid = beamline.state(dofs)
    sides = {"twin": (dofs, states, valid)}
    if args.reference:
        sides["reference"] = load_dataset(args.reference, beamline, args.convention)

    for label, (_, s, v) in sides.items():
        print(f"{label}: {args.beamline if label == 'twin' else args.reference}")
        print("\n".join(summary(s, v)))
    print("\ncentre sensitivity (slope of a least-squares plane; mm/mm or mm/deg):")
    header = "  ".join(f"{label + ' ' + c:>14}" for c in ("cx", "cy") for label in sides)
    print(f"{'dof':>16}  {header}")
    fits = {label: [linear_slopes(d[v], s[v, k]) for k in (0, 1)] for label, (d, s, v) in sides.items()}
    for j, name in enumerate(beamline.dof_names):
        cells = "  ".join(f"{fits[label][k][0][j]:+14.3f}" for k in (0, 1) for label in sides)
        print(f"{name:>16}  {cells}")
    cells = "  ".join(f"{fits[label][k][1]:14.4f}" for k in (0, 1) for label in sides)
    print(f"{'R^2':>16}  {cells}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
