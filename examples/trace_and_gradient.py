"""Trace a beamline, read the spot, and take its gradient with respect to every DOF.

    python examples/trace_and_gradient.py

Units: DOF offsets in mm (x, y, z) and degrees (tilts); the spot [cx, cy, a, b] in mm.
"""

import numpy as np
import torch

import optics_twin

beamline = optics_twin.load("beamlines/system1.yaml")
print("DOFs:", ", ".join(beamline.dof_names))

states, valid = beamline.state(np.zeros((1, len(beamline.dof_names))))  # numpy in, numpy out
print("nominal spot [cx, cy, a, b] mm:", np.round(states[0], 4), "beam arrives:", bool(valid[0]))

# torch in, torch out, with the autograd graph: d(spot)/d(DOFs), mm per mm and mm per degree
dofs = torch.zeros(1, len(beamline.dof_names), dtype=torch.float64, requires_grad=True)
spot, _ = beamline.state(dofs)
(d_cx,) = torch.autograd.grad(spot[0, 0], dofs)
tilt = int(d_cx[0].abs().argmax())  # the DOF that moves the centre most
print(f"d cx / d {beamline.dof_names[tilt]} = {d_cx[0, tilt]:.4f} mm per {beamline.dofs[tilt].unit}")

# the same number by a central finite difference of the traced spot
step = 1e-4
plus, minus = np.zeros((1, len(beamline.dof_names))), np.zeros((1, len(beamline.dof_names)))
plus[0, tilt], minus[0, tilt] = step, -step
finite = (beamline.state(plus)[0][0, 0] - beamline.state(minus)[0][0, 0]) / (2 * step)
print(f"finite difference: {finite:.4f}")
assert abs(finite - d_cx[0, tilt].item()) < 1e-3 * max(1.0, abs(finite))
