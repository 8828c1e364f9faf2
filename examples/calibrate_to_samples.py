"""Calibrate system1's drawing to 200 of the paper's Zemax samples and score it on samples it never saw.

    python examples/calibrate_to_samples.py

A short fit (no random restarts, few iterations): the full one is `python -m optics_twin.calibrate`
(docs/calibration.md). Errors are mean WMAE in mm, `(|dcx| + |dcy|) / 2 + |da| + |db|`.
"""

import optics_twin
from optics_twin.calibrate import FitSettings, calibrate, read_dataset

drawing = optics_twin.load("beamlines/system1.yaml")
data = read_dataset("data/reference/system1_zemax.npz", drawing)  # offsets from nominal, mm and degrees
result = calibrate(
    drawing,
    data,
    max_samples=200,
    n_rays=256,
    settings=FitSettings(restarts=0, iterations=8, seed=0),
    show_progress=False,
)
held = result.report["held_out"]
before = result.report.get("drawing_held_out") or result.report.get("nominal_held_out")
print(f"held-out samples: {len(result.held_out)}; calibrated twin mean WMAE {held['wmae_mean']:.4f} mm")
if before:
    print(f"the drawing on the same samples: {before['wmae_mean']:.4f} mm")
print("the calibrated beamline, as a file would hold it: result.raw; save it with optics_twin.calibrate.save")
