"""Lay system1 out from its measured levers, fit it through the twin's tracer, write the beamline file.

    python -m benchmarks.levers_layout data/reference/system1_zemax.npz --out beamlines/system1_levers.yaml

1. The levers: a least-squares plane of the centres in the DOFs (training samples whose spot lies on the
   sensor). They fix the layout (docs/beamlines.md, "system1 from its levers"): m1's radius from m1.x over
   m1.tilt_y, the camera distance L from m2.tilt_y (2 L), m2's sagittal focal length f from m1.y (m1 moved
   along the beam it meets at 45 degrees shifts the beam it sends by as much: 1 - L / f), hence m2's radius
   at 45 degrees, and the m1-m2 distance from m1.tilt_x's lever (2 (D (1 - L / f) + L) per radian).
2. The geometry: 17 numbers (those four, small tilt offsets of m1 and m2, the camera's offset and tilts, the
   beam's offset and direction) fitted to the training centres, read as the chief ray
   (``readout.centre: chief_ray``), motors moving the pose numbers themselves (no motion matrix).
3. The beam: RMS size and divergence across x and z and the waist's distance (``waist_after``), fitted to
   the semi-axes (2-sigma widths of the traced hits) of the first ``--size-samples`` training samples.

Prints each step's held-out MAE (mm) on the split ``optics_twin.calibrate`` uses (10 %, seed 0).
``--samples N`` fits on the first N training samples only. ``--transfer-part N`` fits on the sim-to-real
protocol's calibration part of N samples instead (:mod:`rl.transfer`, split seed 20261214) and scores on
its machine part, which nothing else of the fit sees. Lengths mm, angles degrees.
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import math
import time
from pathlib import Path

import numpy as np
import torch
import yaml
from scipy.optimize import least_squares

from optics_twin.beamline import Beamline
from optics_twin.calibrate.data import split
from optics_twin.errors import UsageError, error_exit
from optics_twin.pose import rotation_matrix, tilts_from_rotation
from optics_twin.schema import parse_beamline
from rl.transfer.protocol import SPLIT_SEED, part_sha256, split_indices

DOFS = [f"{m}.{f}" for m in ("m1", "m2") for f in ("x", "y", "z", "tilt_x", "tilt_y", "tilt_z")]
GEOMETRY = ["D1", "L", "R1", "R2", "m1_dtx", "m1_dty", "m2_dtx", "m2_dty", "cam_u", "cam_v"]
GEOMETRY += ["cam_tx", "cam_ty", "cam_tz", "beam_x", "beam_z", "beam_ax", "beam_az"]
BEAM = ["size_x", "size_z", "div_x", "div_z", "waist_after"]
HEADER = """\
# system1 of "Action-Attentive Deep Reinforcement Learning for Autonomous Alignment of Beamlines",
# laid out from the first-order levers of the paper's Zemax samples (docs/beamlines.md, "system1 from its
# levers"); system1.yaml is the drawing. The beam arrives along -y, m1 (R ~1000) turns it by 90 degrees
# to -z, m2 (R ~300) by 90 degrees to -x, the camera ~90 mm on reads global -z as x and +y as y. Motors
# move the pose numbers in the global frame (Zemax's object placement), tilts x, new y, new z, about the
# vertex. Written by: python -m benchmarks.levers_layout {data} --out {out}{extra}
# Held out ({held} samples, {split}): {figures}
"""


def tilts_towards(normal) -> list[float]:
    """Tilts (degrees) whose local +z is ``normal`` (unit), tilt_z 0: ``Rx(a) Ry(b) z = normal``."""
    b = math.asin(max(-1.0, min(1.0, normal[0])))
    a = math.atan2(-normal[1] / math.cos(b), normal[2] / math.cos(b))
    return [math.degrees(a), math.degrees(b), 0.0]


def raw_beamline(g: dict, beam: dict | None = None) -> dict:
    """The beamline file (as a dict) of geometry ``g`` and beam ``beam`` (see the module docstring)."""
    d_in, d_1, d_2 = np.array([0, -1.0, 0]), np.array([0, 0, -1.0]), np.array([-1.0, 0, 0])
    n1 = (d_1 - d_in) / np.linalg.norm(d_1 - d_in)
    n2 = (d_2 - d_1) / np.linalg.norm(d_2 - d_1)
    t1 = np.add(tilts_towards(-n1), [g["m1_dtx"], g["m1_dty"], 0.0])  # m1 faces -z: its local z is -n1
    t2 = np.add(tilts_towards(n2), [g["m2_dtx"], g["m2_dty"], 0.0])
    m2 = g["D1"] * d_1
    square = np.stack([np.cross([0, 1.0, 0], -d_2), [0, 1.0, 0], -d_2], axis=1)  # camera x = -z, y = +y
    frame = square @ rotation_matrix(torch.tensor([g["cam_tx"], g["cam_ty"], g["cam_tz"]])).numpy()
    camera = m2 + g["L"] * d_2 + g["cam_u"] * frame[:, 0] + g["cam_v"] * frame[:, 1]
    ax, az = math.radians(g["beam_ax"]), math.radians(g["beam_az"])
    ranges = {"x": [-1, 1], "y": [-1, 1], "z": [-1, 1], "tilt_x": [-0.5, 0.5], "tilt_y": [-0.5, 0.5]}
    ranges["tilt_z"] = [-0.5, 0.5]
    beam = beam or {"size_x": 1.5, "size_z": 2.0, "div_x": 0.0, "div_z": 0.0, "waist_after": 0.0}
    return {
        "name": "system1_levers",
        "description": "Laser, two concave mirrors at 45 degrees in crossed planes (12 adjustable DOFs), "
        "5.12 x 4.096 mm camera; the layout the Zemax samples' levers give.",
        "rays": 1024,
        "source": {
            "type": "synchrotron",  # Gaussian in position and angle, its own size and divergence across x and z
            "position": [float(g["beam_x"]), 200.0, float(g["beam_z"])],
            "direction": [math.sin(ax), -1.0, math.sin(az)],
            "up": [0.0, 0.0, 1.0],
            "size": [abs(float(beam["size_x"])), abs(float(beam["size_z"]))],
            "divergence": [abs(float(beam["div_x"])), abs(float(beam["div_z"]))],
            "waist_after": float(beam["waist_after"]),
        },
        "elements": [
            {"name": "m1", "type": "concave", "radius": float(g["R1"]), "pose": pose([0, 0, 0], t1), "facing": "-z",
             "aperture": {"diameter": 25.4}, "adjust": copy.deepcopy(ranges)},
            {"name": "m2", "type": "concave", "radius": float(g["R2"]), "pose": pose(m2, t2),
             "aperture": {"diameter": 25.4}, "adjust": copy.deepcopy(ranges)},
        ],
        "detector": {
            "pose": pose(camera, tilts_from_rotation(frame)),
            "width": 5.12, "height": 4.096, "pixels": [1280, 1024],
            "readout": {"centre": "chief_ray"},
        },
    }  # fmt: skip


def pose(position, tilts) -> dict:
    """A pose mapping from a position (mm) and tilts (degrees)."""
    return dict(
        zip(("x", "y", "z", "tilt_x", "tilt_y", "tilt_z"), [float(v) for v in (*position, *tilts)], strict=True)
    )


def build(raw: dict) -> Beamline:
    return Beamline(parse_beamline(copy.deepcopy(raw), "<levers>"), "<levers>")


def levers(params: np.ndarray, state: np.ndarray) -> dict:
    """The layout's four numbers from a plane of the centres in the DOFs (mm per mm, mm per degree)."""
    design = np.c_[np.ones(len(params)), params]
    cx, cy = (np.linalg.lstsq(design, state[:, k], rcond=None)[0][1:] for k in (0, 1))
    lever = lambda row, name: row[DOFS.index(name)]  # noqa: E731
    per_rad = 180.0 / math.pi
    r1 = lever(cx, "m1.tilt_y") * per_rad / abs(lever(cx, "m1.x"))
    length = abs(lever(cx, "m2.tilt_y")) * per_rad / 2.0
    f_sagittal = length / (1.0 - lever(cy, "m1.y"))
    r2 = 2.0 * f_sagittal * math.cos(math.radians(45.0))
    d1 = (lever(cy, "m1.tilt_x") * per_rad / 2.0 - length) / (1.0 - length / f_sagittal)
    return {"D1": d1, "L": length, "R1": r1, "R2": r2}


def whole_spots(state: np.ndarray) -> np.ndarray:
    """Which samples' spots lie whole on the sensor (the rows the layout is fitted on)."""
    return (np.abs(state[:, 0]) < 2.5) & (np.abs(state[:, 1]) < 2.0) & (state[:, 2] > 0)


def fit_layout(params: np.ndarray, state: np.ndarray, size_samples: int = 300, report=None) -> dict:
    """The beamline file (as a dict) laid out from the levers of samples ``params`` (n, 12) mm and degrees,
    ``state`` (n, 4) mm and fitted to them: geometry to the centres of the whole spots, the beam to the
    semi-axes of the first ``size_samples`` of those. ``report(raw, tag)``, if given, is called after
    each step (the levers alone, then everything fitted)."""
    whole = whole_spots(state)
    fit_params, fit_state = params[whole], state[whole]
    first = levers(fit_params, fit_state)
    print("from the levers: " + ", ".join(f"{k} {v:.2f} mm" for k, v in first.items()), flush=True)
    geometry = dict.fromkeys(GEOMETRY, 0.0) | first
    if report:
        report(raw_beamline(geometry), "levers only")

    def centres(values):
        g = dict(zip(GEOMETRY, values, strict=True))
        u, v = build(raw_beamline(g)).chief_ray_hit(fit_params, len(fit_params))
        return np.r_[u.numpy() - fit_state[:, 0], v.numpy() - fit_state[:, 1]]

    fitted = least_squares(centres, [geometry[k] for k in GEOMETRY], x_scale="jac", max_nfev=400)
    geometry = dict(zip(GEOMETRY, fitted.x, strict=True))
    print("geometry fitted: " + ", ".join(f"{k} {v:.4f}" for k, v in geometry.items()), flush=True)
    size_params, size_state = fit_params[:size_samples], fit_state[:size_samples]

    def sizes(values):
        model, _ = build(raw_beamline(geometry, dict(zip(BEAM, values, strict=True)))).state(size_params)
        return np.r_[model[:, 2] - size_state[:, 2], model[:, 3] - size_state[:, 3]]

    best = None
    for waist_after in (1000.0, 6000.0, -6000.0):  # converging and diverging starts
        beam0 = [1.0, 1.0, 0.013, 0.008, waist_after]
        result = least_squares(sizes, beam0, x_scale="jac", max_nfev=200)
        if best is None or result.cost < best.cost:
            best = result
    beam = dict(zip(BEAM, best.x, strict=True))
    print("beam fitted: " + ", ".join(f"{k} {v:.6g}" for k, v in beam.items()), flush=True)
    raw = raw_beamline(geometry, beam)
    if report:
        report(raw, "levers, geometry and beam fitted")
    return raw


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("data", help="system1's samples (.npz with params and state)")
    parser.add_argument("--out", required=True, help="beamline YAML to write")
    parser.add_argument("--samples", type=int, default=None, help="fit on the first N training samples only")
    parser.add_argument("--size-samples", type=int, default=300, help="training samples the beam is fitted on")
    parser.add_argument(
        "--transfer-part", type=int, metavar="N", help="fit on rl.transfer's N-sample calibration part instead"
    )
    args = parser.parse_args(argv)
    if args.transfer_part is not None and args.samples:
        parser.error("--samples and --transfer-part choose the fitted rows two ways: give one")
    data = np.load(args.data)
    params, state = data["params"], data["state"]
    if params.ndim != 2 or params.shape[1] != len(DOFS):
        shape = f"(n, {len(DOFS)})"
        return error_exit(UsageError(f"{args.data}: params must be {shape}, system1's DOFs; got {params.shape}"))
    if args.transfer_part is not None and not 0 < args.transfer_part < len(params):
        return error_exit(UsageError(f"--transfer-part {args.transfer_part}: must be between 1 and {len(params) - 1}"))
    if args.transfer_part:  # the protocol's machine part is scored, never fitted
        train, held = split_indices(len(params), args.transfer_part, SPLIT_SEED)
    else:
        train, held = split(len(params), 0.1, 0, max_samples=args.samples)
    scored = held[state[held, 2] > 0]
    start = time.perf_counter()
    errors = {}

    def held_out(raw, tag):
        model, valid = build(raw).state(params[scored])
        e = np.abs(model - state[scored])
        errors["e"], errors["wmae"] = e, (e[:, :2].mean(1) + e[:, 2] + e[:, 3]).mean()
        mae = " ".join(f"{k} {v:.5f}" for k, v in zip(("cx", "cy", "a", "b"), e.mean(0), strict=True))
        print(
            f"{tag}: held-out MAE {mae}  WMAE {errors['wmae']:.5f} mm ({time.perf_counter() - start:.0f} s)", flush=True
        )

    raw = fit_layout(params[train], state[train], args.size_samples, held_out)
    e, wmae = errors["e"], errors["wmae"]
    digest = hashlib.sha256(Path(args.data).read_bytes()).hexdigest()
    if args.transfer_part:  # as rl.transfer names (and hashes) its calibration part
        label = f"{args.data} [calibration part of split {SPLIT_SEED}]"
        digest = part_sha256(digest, train)
        raw["calibration"] = {
            "data": {"file": label, "sha256": digest, "convention": "offsets"},
            "split": {"holdout": 0.0, "seed": 0, "max_samples": None, "train_samples": len(train)},
        }
    else:
        raw["calibration"] = {
            "data": {"file": str(args.data), "sha256": digest, "convention": "offsets"},
            "split": {"holdout": 0.1, "seed": 0, "max_samples": args.samples},
        }
    extra = f" --samples {args.samples}" if args.samples else ""
    extra += f" --transfer-part {args.transfer_part}" if args.transfer_part else ""
    extra += f" --size-samples {args.size_samples}" if args.size_samples != 300 else ""
    figures = f"centres {e[:, 0].mean():.4f} / {e[:, 1].mean():.4f}, a {e[:, 2].mean():.4f}, b {e[:, 3].mean():.4f}"
    header = HEADER.format(
        data=args.data,
        out=args.out,
        extra=extra,
        held=len(scored),
        split=f"rl.transfer's machine part, split {SPLIT_SEED}" if args.transfer_part else "split 10 %, seed 0",
        figures=f"{figures}, WMAE {wmae:.4f} mm",
    )
    Path(args.out).write_text(header + yaml.safe_dump(raw, sort_keys=False))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
