"""What a calibrated twin still misses: the structure of its residuals against the measured samples.

    python -m benchmarks.calibration_residuals beamlines/system1_calibrated.yaml data/reference/system1_zemax.npz
    python -m benchmarks.calibration_residuals beamlines/system1_calibrated.yaml data/reference/system1_zemax.npz \
        --out runs/residuals/system1

The residual ``measured - twin`` of each state component on the file's own calibration split is fitted,
on its training rows, by a linear and by a quadratic function of the DOFs (standardised to [-1, 1] over
their ranges; robust Huber loss at 0.01 mm), and scored on the held-out rows. If the quadratic removes
what the linear cannot, the twin misses a second-order effect of the DOFs named in the largest terms
(printed in um at the range's end): physics to find, not noise. It also prints the residual in the file's
row order, in blocks: samples measured in several batches (a machine that changed between them) show as
steps. With ``--out``, residual plots against every DOF (``residuals.png``) and against the row
(``rows.png``). Lengths in mm, the printed terms in um.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import optics_twin
from benchmarks.polynomial_fits import quadratic_features, robust_fit, standardise
from optics_twin.calibrate import predict, read_dataset, training_rows
from optics_twin.errors import OpticsTwinError, error_exit

NAMES = ("cx", "cy", "a", "b")


def print_batches(residual: np.ndarray, both: np.ndarray, blocks: int = 20) -> None:
    """The residual in the file's row order, in ``blocks`` equal blocks: its median per centre component and
    the share of rows off by more than 0.1 mm (WMAE). Samples measured in several batches of a drifting
    machine show as steps between blocks, which no function of the DOFs can follow."""
    print(f"in the file's row order ({blocks} blocks): first row, median measured - twin cx, cy (mm), off > 0.1 mm")
    weights = np.array([0.5, 0.5, 1.0, 1.0])
    for rows in np.array_split(np.arange(len(residual)), blocks):
        kept = rows[both[rows]]
        if len(kept) == 0:
            continue
        med = np.median(residual[kept, :2], axis=0)
        off = (np.abs(residual[kept]) @ weights > 0.1).mean()
        print(f"  {rows[0]:6d}  {med[0]:+.4f}  {med[1]:+.4f}  {100 * off:5.1f} %")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.calibration_residuals", description=__doc__)
    parser.add_argument("beamline", help="a calibrated beamline YAML (its calibration block names the split)")
    parser.add_argument("data", help="the dataset it was calibrated on (.npz)")
    parser.add_argument("--terms", type=int, default=6, help="largest quadratic terms printed per component")
    parser.add_argument("--out", help="folder for residuals.png")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        beamline = optics_twin.load(args.beamline)
        data = read_dataset(args.data, beamline)
        train, held = training_rows(beamline, data)
    except OpticsTwinError as error:
        return error_exit(error)
    states, valid = predict(beamline, data.dofs)
    both = valid & data.valid
    train, held = train[both[train]], held[both[held]]
    residual = data.states - states
    low, high = beamline.dof_bounds
    u = standardise(data.dofs, low, high)
    quadratic, pairs = quadratic_features(u)
    labels = [*beamline.dof_names, *(f"{beamline.dof_names[i]}*{beamline.dof_names[j]}" for i, j in pairs)]
    print(f"{args.beamline} on {args.data}: {len(train)} training and {len(held)} held-out rows with a spot in both")
    print("held-out MAE (mm): twin -> twin + linear fit of its residual -> twin + quadratic fit of its residual")
    for c, name in enumerate(NAMES):
        linear = robust_fit(u[train], residual[train, c])
        square = robust_fit(quadratic[train], residual[train, c])
        mae = [
            np.abs(residual[held, c]).mean(),
            np.abs(residual[held, c] - np.column_stack([u[held], np.ones(len(held))]) @ linear).mean(),
            np.abs(residual[held, c] - np.column_stack([quadratic[held], np.ones(len(held))]) @ square).mean(),
        ]
        top = np.argsort(-np.abs(square[:-1]))[: args.terms]
        terms = ", ".join(f"{labels[k]} {1e3 * square[k]:+.1f}" for k in top)
        print(f"  {name:>2}: {mae[0]:.5f} -> {mae[1]:.5f} -> {mae[2]:.5f}   largest terms (um): {terms}")
    print_batches(residual, both)
    if args.out:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        rows = np.concatenate([train, held])
        fig, axes = plt.subplots(4, len(beamline.dofs), figsize=(1.6 * len(beamline.dofs), 6.4), sharey="row")
        for c, name in enumerate(NAMES):
            for j, dof in enumerate(beamline.dofs):
                ax = axes[c, j]
                ax.plot(data.dofs[rows, j], 1e3 * residual[rows, c], ",", alpha=0.5)
                ax.axhline(0, color="k", lw=0.5)
                ax.tick_params(labelsize=6)
                if c == 3:
                    ax.set_xlabel(f"{dof.name} ({dof.unit})", fontsize=6)
            axes[c, 0].set_ylabel(f"{name} residual (um)", fontsize=7)
        fig.suptitle(f"{beamline.name}: measured - twin, against each DOF", fontsize=9)
        fig.tight_layout()
        fig.savefig(out / "residuals.png", dpi=110)
        fig, axes = plt.subplots(4, 1, figsize=(8, 6.4), sharex=True)
        for c, name in enumerate(NAMES):
            axes[c].plot(np.flatnonzero(both), 1e3 * residual[both, c], ",")
            axes[c].set_ylabel(f"{name} (um)", fontsize=7)
        axes[-1].set_xlabel("row of the data file")
        fig.suptitle(f"{beamline.name}: measured - twin, in the file's order (a batch shows as a step)", fontsize=9)
        fig.tight_layout()
        fig.savefig(out / "rows.png", dpi=110)
        print(f"wrote {out / 'residuals.png'} and {out / 'rows.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
