"""Align system1 with the model-based aligner: the twin's Jacobian, corrected online by each measurement.

    python examples/align_with_the_model.py

Here the machine is the twin itself; on a real beamline the same aligner runs as a Bluesky plan
(docs/beamline-use.md). Targets and the spot in mm; success is WMAE <= 0.05 mm.
"""

import numpy as np

import optics_twin
from optics_twin.backends import RaytraceBackend
from rl.aligners import make_aligner
from rl.aligners.base import run_aligner
from rl.env import AlignmentTask
from rl.evaluate import evaluation_pairs

beamline = optics_twin.load("beamlines/system1.yaml")
task = AlignmentTask(RaytraceBackend(beamline), max_steps=10)
pairs = evaluation_pairs(task, 5, seed=3)  # seeded (start DOFs, start spot, target spot)
aligner = make_aligner("gradient", beamline)
result = run_aligner(aligner, task, pairs, max_steps=10, epsilon=0.05)
for i, (target, steps) in enumerate(zip(pairs[2], result.steps, strict=True)):
    reached = "reached" if result.success[i] else "missed"
    print(f"target {np.round(target, 3)} mm: {reached} in {steps} measurements")
print(f"coverage {result.success.mean():.2f}")
