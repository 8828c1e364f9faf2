"""Rerun recordings of a beamline: mirrors, rays, the detector spot, and (for episodes) the agent's steps.

Entities (all lengths mm, world frame right-handed as the YAML's):

* ``world/beamline/<element>``: a ``Transform3D`` (the element's pose) with its ``surface`` mesh (the
  real shape within its aperture); ``world/beamline/<detector>/sensor``; ``world/source``.
* ``world/rays/arrived`` and ``world/rays/lost_at_<element>``: one ``LineStrips3D`` batch each, rays
  coloured by fate (green arrived, red-orange lost), capped at ``max_rays`` rays drawn.
* ``optics/top``, ``optics/side``: for an X-ray beamline (optics at the end of a long drift), its rays
  and mirrors in 2-D, stretched across the beam so that a grazing mirror's deflection shows.
* ``detector/hits`` (points), ``detector/ellipse`` (the 2-sigma spot ellipse), ``detector/target``,
  ``detector/sensor`` (outline) and ``detector/image`` (hit histogram on the YAML's pixel grid), in
  detector mm with y drawn upwards.
* For episodes, on the ``step`` timeline: ``metrics/wmae`` and ``metrics/epsilon``, ``state/<c>`` and
  ``target/<c>``, ``dofs/<name>``, and ``attention`` (a bar chart of the actor's weights).

A default blueprint puts the 3D view, the detector and the plots side by side. Nothing here spawns a
viewer unless asked (``spawn=True``).
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import torch

from optics_twin.beamline import Beamline, Spot
from optics_twin.errors import UsageError
from optics_twin.pose import rotation_matrix
from viz.meshes import detector_mesh, mirror_mesh, optics_window

ARRIVED = (80, 200, 120)
LOST = (235, 110, 60)
MIRROR = (170, 185, 205)
SENSOR = (90, 120, 230)


def blueprint(episode: bool = False, optics: bool = False) -> rrb.Blueprint:
    """3D beamline on the left; the detector (and for episodes, WMAE and attention) on the right; with
    ``optics``, the optics' region of an X-ray beamline drawn stretched across the beam."""
    right: list = [rrb.Spatial2DView(origin="detector", name="detector (mm, y up)")]
    if optics:
        right += [
            rrb.Spatial2DView(origin="optics/top", name="optics from above (z, x stretched)"),
            rrb.Spatial2DView(origin="optics/side", name="optics from the side (z, y stretched)"),
        ]
    if episode:
        right += [
            rrb.TimeSeriesView(origin="metrics", name="WMAE (mm)"),
            rrb.TimeSeriesView(origin="state", name="state vs target (mm)", contents=["state/**", "target/**"]),
            rrb.BarChartView(origin="attention", name="attention weights"),
        ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="world", name="beamline (mm)"), rrb.Vertical(*right), column_shares=[3, 2]
        ),
        collapse_panels=True,
    )


def open_recording(
    name: str, save: str | Path | None = None, spawn: bool = False, episode: bool = False, optics: bool = False
):
    """A recording stream that writes ``save`` (.rrd) and/or spawns a viewer, with the default blueprint."""
    rec = rr.RecordingStream(application_id="optics_twin", recording_id=name)
    if save is not None:
        rec.save(str(save), default_blueprint=blueprint(episode, optics))
    if spawn:
        _spawn_viewer(rec, blueprint(episode, optics))
    return rec


def close_recording(rec) -> None:
    """Flush and close; a viewer that never came up (no display, say) is a clear error, not a traceback."""
    try:
        rec.flush()
    except RuntimeError as error:
        reason = str(error).strip().splitlines()[0]
        raise UsageError(
            f"the Rerun viewer did not take the recording ({reason}); on a machine without a "
            "display use --save FILE.rrd and open it elsewhere with `rerun FILE.rrd`"
        ) from None
    finally:
        rec.disconnect()
        _MESHES_LOGGED.discard(id(rec))


def _spawn_viewer(rec, default_blueprint) -> None:
    """Start the Rerun viewer that ships with rerun-sdk (in this interpreter's bin folder, even when the
    virtual environment is not activated); a clear error, not a traceback, if it cannot start."""
    bin_dir = str(Path(sys.executable).parent)
    if bin_dir not in os.environ.get("PATH", "").split(os.pathsep):
        os.environ["PATH"] = bin_dir + os.pathsep + os.environ.get("PATH", "")
    try:
        rec.spawn(default_blueprint=default_blueprint)
    except RuntimeError as error:
        reason = str(error).strip().splitlines()[0]
        raise UsageError(
            f"could not start the Rerun viewer ({reason}); use --save FILE.rrd and open it later with `rerun FILE.rrd`"
        ) from None


def _element_poses(beamline: Beamline, dofs=None, offsets=None) -> tuple[np.ndarray, np.ndarray]:
    mirrors, detector = beamline.poses(None if dofs is None else torch.as_tensor(np.atleast_2d(dofs)), offsets)
    return mirrors[0].numpy(), detector[0].numpy()


def _log_transform(rec, path: str, pose: np.ndarray, static: bool) -> None:
    rotation = rotation_matrix(torch.as_tensor(pose[3:6])).numpy()
    rec.log(path, rr.Transform3D(translation=pose[:3], mat3x3=rotation), static=static)


_MESHES_LOGGED: set[int] = set()  # recordings (by id) whose static meshes are already logged


def log_beamline(rec, beamline: Beamline, dofs=None, offsets=None, static: bool = True, poses=None) -> None:
    """Mirrors (meshes, static) placed by their poses (static, or on the current time for episodes);
    ``poses``: ``(mirror poses (K, 6), detector pose (6,))`` already computed (a :class:`Scene`'s)."""
    mirror_poses, detector_pose = poses if poses is not None else _element_poses(beamline, dofs, offsets)
    first = static or id(rec) not in _MESHES_LOGGED
    for mirror, pose in zip(beamline.mirrors, mirror_poses, strict=True):
        path = f"world/beamline/{mirror.name}"
        _log_transform(rec, path, pose, static)
        if first:
            mesh = mirror_mesh(mirror)
            rec.log(
                f"{path}/surface",
                rr.Mesh3D(
                    vertex_positions=mesh.vertices,
                    triangle_indices=mesh.faces,
                    vertex_normals=mesh.vertex_normals,
                    albedo_factor=MIRROR,
                ),
                static=True,
            )
    path = f"world/beamline/{beamline.detector.name}"
    _log_transform(rec, path, detector_pose, static)
    sensor = detector_mesh(beamline.detector.width, beamline.detector.height)
    rec.log(
        f"{path}/sensor",
        rr.Mesh3D(vertex_positions=sensor.vertices, triangle_indices=sensor.faces, albedo_factor=SENSOR),
        static=True,
    )
    rec.log("world/source", rr.Points3D([beamline.source.position], radii=1.0, labels=["source"]), static=True)
    _MESHES_LOGGED.add(id(rec))


def ray_strips(beamline: Beamline, spot: Spot, index: int = 0, max_rays: int = 200) -> dict[str, list[np.ndarray]]:
    """Ray polylines (mm) by fate: ``{"arrived": [...], "lost_at_<element>": [...]}``."""
    if spot.result.paths is None:
        raise ValueError("ray_strips needs a trace with paths (Beamline.spot(..., paths=True))")
    paths = spot.result.paths[index].detach().cpu().numpy()
    lost_at = spot.result.lost_at[index].cpu().numpy()
    names = beamline.element_names
    strips: dict[str, list[np.ndarray]] = {}
    for ray in range(min(max_rays, len(paths))):
        k = int(lost_at[ray])
        key = "arrived" if k < 0 else f"lost_at_{names[k]}"
        end = len(names) + 1 if k < 0 else k + 2  # source, mirrors..., detector; stop where it was lost
        strips.setdefault(key, []).append(paths[ray, :end])
    return strips


def log_rays(rec, beamline: Beamline, spot: Spot, index: int = 0, max_rays: int = 200) -> dict[str, int]:
    """Log the ray batches; return how many strips went to each entity."""
    strips = ray_strips(beamline, spot, index, max_rays)
    for key in ["arrived"] + [f"lost_at_{n}" for n in beamline.element_names]:
        batch = strips.get(key, [])
        color = ARRIVED if key == "arrived" else LOST
        label = "arrived" if key == "arrived" else f"lost at {key.removeprefix('lost_at_')}"
        rec.log(f"world/rays/{key}", rr.LineStrips3D(batch, colors=color, radii=0.05, labels=[label] * len(batch)))
    return {k: len(v) for k, v in strips.items()}


def log_optics_views(rec, beamline: Beamline, spot: Spot, mirror_poses, window, max_rays: int = 200) -> None:
    """``optics/top`` and ``optics/side``: the rays and mirror outlines in the optics' region (``window``,
    z limits in mm) as 2-D strips, z along and the transverse coordinate stretched so that the region
    drawn is a third as tall as it is long: where a grazing mirror is seen to deflect the beam. The
    stretch factor is in each entity's label."""
    strips = ray_strips(beamline, spot, max_rays=max_rays)
    rays = [p for batch in strips.values() for p in batch]
    for view, axis in (("top", 0), ("side", 1)):
        clipped = [p[p[:, 2] >= window[0] - 0.5 * (window[1] - window[0])] for p in rays]
        clipped = [p for p in clipped if len(p) >= 2]
        inside = np.concatenate([p[:, axis] for p in clipped]) if clipped else np.zeros(1)
        stretch = (window[1] - window[0]) / 3.0 / max(float(np.ptp(inside)), 1e-3)
        for key, batch in strips.items():
            lines = [np.column_stack([p[:, 2], -stretch * p[:, axis]]) for p in batch if len(p) >= 2]
            color = ARRIVED if key == "arrived" else LOST
            rec.log(f"optics/{view}/rays/{key}", rr.LineStrips2D(lines, colors=color), static=True)
        outlines = []
        for mirror, pose in zip(beamline.mirrors, mirror_poses, strict=True):
            points = mirror_mesh(mirror, resolution=8).vertices
            placed = points @ rotation_matrix(torch.as_tensor(pose[3:6])).numpy().T + pose[:3]
            order = np.argsort(placed[:, 2])
            outlines.append(np.column_stack([placed[order, 2], -stretch * placed[order, axis]]))
        rec.log(
            f"optics/{view}/mirrors",
            rr.LineStrips2D(
                outlines, colors=MIRROR, labels=[f"{m.name} (across x{stretch:.3g})" for m in beamline.mirrors]
            ),
            static=True,
        )


def _ellipse(cx, cy, major, minor, angle_deg, n=96) -> np.ndarray:
    t = np.linspace(0, 2 * np.pi, n)
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    x, y = major * np.cos(t), minor * np.sin(t)
    return np.column_stack([cx + c * x - s * y, -(cy + s * x + c * y)])  # y drawn upwards


def detector_image(beamline: Beamline, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Hit counts on the detector's pixel grid (rows from top = +y), uint16."""
    width, height = beamline.detector.width, beamline.detector.height
    nx, ny = beamline.spec.detector.pixels or (256, max(1, round(256 * height / width)))
    counts, _, _ = np.histogram2d(u, v, bins=[nx, ny], range=[[-width / 2, width / 2], [-height / 2, height / 2]])
    return np.clip(counts.T[::-1], 0, 65535).astype(np.uint16)


def log_detector(rec, beamline: Beamline, spot: Spot, index: int = 0, target=None) -> int:
    """Hits, spot ellipse, target ellipse, sensor outline and image; return the number of hits logged."""
    arrived = spot.result.arrived[index].cpu().numpy()
    u = spot.result.u[index].detach().cpu().numpy()[arrived]
    v = spot.result.v[index].detach().cpu().numpy()[arrived]
    width, height = beamline.detector.width, beamline.detector.height
    rec.log(
        "detector/sensor", rr.Boxes2D(centers=[0, 0], half_sizes=[width / 2, height / 2], colors=SENSOR), static=True
    )
    rec.log("detector/hits", rr.Points2D(np.column_stack([u, -v]), radii=0.004 * width, colors=ARRIVED))
    stats = spot.stats
    if bool(stats.valid[index]):
        cx, cy = float(stats.state[index, 0]), float(stats.state[index, 1])
        strip = _ellipse(cx, cy, float(stats.major[index]), float(stats.minor[index]), float(stats.angle_deg[index]))
        rec.log("detector/ellipse", rr.LineStrips2D([strip], colors=(255, 220, 80), labels=["spot (2 sigma)"]))
    else:
        rec.log("detector/ellipse", rr.LineStrips2D([], labels=[]))
    if target is not None:
        tx, ty, ta, tb = (float(x) for x in target)
        rec.log(
            "detector/target",
            rr.LineStrips2D([_ellipse(tx, ty, ta, tb, 0.0)], colors=(240, 80, 200), labels=["target"]),
        )
    image = detector_image(beamline, u, v)
    ny, nx = image.shape
    rec.log(
        "detector/image", rr.Transform3D(translation=[-width / 2, -height / 2, 0], scale=[width / nx, height / ny, 1.0])
    )
    rec.log("detector/image", rr.Image(image))
    return len(u)


def record_trace(
    beamline: Beamline, offsets=None, n_rays=None, seed=None, save=None, spawn=False, max_rays: int = 200
) -> dict:
    """Trace one configuration with paths and log it all; return counts of what was logged."""
    scene = beamline.scene(offsets=offsets, n_rays=n_rays, seed=seed)
    spot, mirror_poses, detector_pose = scene.spot, scene.mirror_poses, scene.detector_pose
    window = optics_window(mirror_poses, detector_pose, np.asarray(beamline.source.position, float))
    rec = open_recording(f"trace-{beamline.name}", save=save, spawn=spawn, optics=window is not None)
    log_beamline(rec, beamline, poses=(mirror_poses, detector_pose))
    strips = log_rays(rec, beamline, spot, max_rays=max_rays)
    hits = log_detector(rec, beamline, spot)
    if window is not None:
        log_optics_views(rec, beamline, spot, mirror_poses, window, max_rays)
    close_recording(rec)
    return {"strips": strips, "hits": hits, "spot": spot}
