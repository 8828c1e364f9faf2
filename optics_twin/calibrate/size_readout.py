"""An empirical size readout that depends on the motors: what calibration adds where geometry stops.

On the paper's system1 data the measured semi-axes do not respond to the motors as any geometry near
the drawing does (the b semi-axis falls with m1.tilt_y in the data, -0.054 mm/deg, and rises in every
fitted twin, +0.02 to +0.03; the data's a and b are positively correlated, the twin's 2-sigma widths
negatively): a camera's or Zemax's spot fit is not the hits' second moments. After the geometry fit,
this module fits what is left of the semi-axes, ``measured - reported``, as a linear function of the
DOFs, and writes it into the file's ``detector.readout`` (``offset`` and ``dof_slopes``). It is a
measurement model, labelled as such, never geometry: centres are left to the geometry, which
explains them (their residual is microns), and the poses, surfaces and source are not touched.

The fit is robust (soft-L1 at ``residual_scale`` mm, like the geometry fit) with a Gaussian prior
of width ``prior_width`` mm per DOF half-range on each slope, so a DOF the data does not move keeps
a slope of about zero. Units: mm, and mm per DOF unit (mm or degree).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from scipy.optimize import least_squares

from optics_twin.beamline import Beamline
from optics_twin.schema import parse_beamline

SIZE_COMPONENTS = (2, 3)  # a, b in [cx, cy, a, b]


@dataclass
class SizeReadoutFit:
    """What :func:`fit_size_readout` found: per semi-axis an offset change (mm) and slopes (D,) mm per DOF unit."""

    offset: np.ndarray  # (2,) added to the readout offset of a and b, mm
    slopes: np.ndarray  # (2, D) mm of a, b per unit of each DOF
    samples: int  # samples with a spot in both the data and the twin
    residual_before: float  # mean |measured - reported| over a and b, mm
    residual_after: float


def without_slopes(beamline: Beamline) -> Beamline:
    """The same beamline with its readout's ``dof_slopes`` removed (geometry, scale and offset only)."""
    raw = beamline.spec.model_dump(mode="json", exclude_none=True, warnings=False)
    raw.get("detector", {}).get("readout", {}).pop("dof_slopes", None)
    return Beamline(parse_beamline(raw, beamline.path), beamline.path)


def fit_size_readout(
    beamline: Beamline,
    dofs: np.ndarray,
    states: np.ndarray,
    valid: np.ndarray,
    *,
    prior_width: float = 0.02,
    residual_scale: float = 0.01,
) -> SizeReadoutFit:
    """Fit the semi-axes' residual of ``beamline`` (any slopes it has are ignored) on measured samples.

    ``dofs`` (n, D) offsets from nominal (mm, degrees), ``states`` (n, 4) mm, ``valid`` (n,) whether the
    data saw a spot. Samples the twin loses are skipped.
    """
    plain = without_slopes(beamline)
    with torch.no_grad():
        reported, arrived = plain.state(np.asarray(dofs, float))
    reported, arrived = np.asarray(reported, float), np.asarray(arrived, bool)
    both = arrived & np.asarray(valid, bool)
    dofs_used = np.asarray(dofs, float)[both]
    residual = np.asarray(states, float)[both][:, SIZE_COMPONENTS] - reported[both][:, SIZE_COMPONENTS]
    low, high = beamline.dof_bounds
    half = np.where(high > low, (high - low) / 2.0, 1.0)
    x = dofs_used / half  # DOFs in half-ranges: one prior width means the same for mm and degrees
    d = x.shape[1]
    offset, slopes = np.zeros(2), np.zeros((2, d))
    for j in range(2):

        def residuals(p, j=j):
            fit = (residual[:, j] - p[0] - x @ p[1:]) / residual_scale
            return np.concatenate([fit, p[1:] / prior_width])

        def jac(p, j=j):
            top = -np.column_stack([np.ones(len(x)), x]) / residual_scale
            bottom = np.column_stack([np.zeros(d), np.eye(d) / prior_width])
            return np.vstack([top, bottom])

        solution = least_squares(residuals, np.zeros(d + 1), jac=jac, loss="soft_l1", method="trf")
        offset[j], slopes[j] = solution.x[0], solution.x[1:] / half
    after = residual - offset - dofs_used @ slopes.T
    return SizeReadoutFit(
        offset=offset,
        slopes=slopes,
        samples=int(both.sum()),
        residual_before=float(np.abs(residual).mean()) if len(residual) else float("nan"),
        residual_after=float(np.abs(after).mean()) if len(after) else float("nan"),
    )


def write_size_readout(raw: dict, beamline: Beamline, fit: SizeReadoutFit) -> dict:
    """``raw`` (a YAML-ready beamline spec of ``beamline``) with the fit written into ``detector.readout``."""
    readout = raw["detector"].setdefault("readout", {})
    scale, offset = beamline.readout_scale.copy(), beamline.readout_offset.copy()
    offset[list(SIZE_COMPONENTS)] += fit.offset
    readout["scale"] = [float(v) for v in scale]
    readout["offset"] = [float(v) for v in offset]
    readout["dof_slopes"] = {
        name: [0.0, 0.0, float(fit.slopes[0, k]), float(fit.slopes[1, k])] for k, name in enumerate(beamline.dof_names)
    }
    return raw


def provenance(fit: SizeReadoutFit, geometry_held_out: dict | None) -> dict:
    """The ``size_readout`` entry of a calibrated file's ``calibration`` block (geometry_held_out rounded)."""
    return {
        "fitted": "linear in the DOFs (detector.readout.offset and dof_slopes for a, b)",
        "samples": fit.samples,
        "mean_abs_size_residual_mm": {"before": round(fit.residual_before, 6), "after": round(fit.residual_after, 6)},
        "geometry_only_held_out": geometry_held_out,
    }
