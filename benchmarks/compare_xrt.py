"""The twin against xrt, ray by ray: the same rays through the same geometry in both tracers.

For each beamline, at its nominal DOFs and at random settings, the twin's source rays are handed to xrt
(the ray tracer synchrotron facilities use; pip-installable, never imported by the twin itself), the
beamline is rebuilt in xrt's objects and frame, and the two are compared at every element: the global
hit points (mm), the directions leaving (rad), where each ray was lost, and the detector's local
coordinates. xrt finds intersections with its own root finder on the surface's height, and places and
turns each element with its own rotations; what is shared is only the geometry's definition:

* toroids are the exact torus (xrt's ``ToroidMirror`` is parabolic along the beam, so an ``OE`` with the
  torus' height is used; blop's own ``ToroidMirror`` model is compared separately, by spot widths);
* ellipses and paraboloids are defined by their foci (|X - F1| + |X - F2| = p + q; |X - F| = distance to
  the directrix), solved for the height by Newton's method here, independently of the twin's quadric;
* slits are xrt ``RectangularAperture`` blades, the detector an xrt ``Screen`` with the twin's axes.

Frames: xrt has y along the beam and z up; the twin's files have z along the beam and y up, so a point
is (x, y, z)_xrt = (-x, z, y)_twin. Run: ``python -m benchmarks.compare_xrt [BEAMLINE ...] --settings 50``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

import optics_twin
from optics_twin.errors import OpticsTwinError, error_exit
from optics_twin.pose import rotation_matrix, tilts_from_rotation
from optics_twin.surfaces import Ellipsoid, EllipticCylinder, Paraboloidal, Plane, Slit, Toroid

TWIN_TO_XRT = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
"""(x, y, z)_xrt = TWIN_TO_XRT @ (x, y, z)_twin (a proper rotation: its determinant is +1)."""

EXAMPLES = ("beamlines/kb_blop.yaml", "beamlines/kb_synchrotron.yaml", "beamlines/toroid_slope_errors.yaml")


def _xrt():
    try:
        import xrt.backends.raycing as raycing
        import xrt.backends.raycing.apertures as rapertures
        import xrt.backends.raycing.oes as roes
        import xrt.backends.raycing.screens as rscreens
        import xrt.backends.raycing.sources as rsources
    except ImportError as error:  # pragma: no cover - exercised only without xrt
        raise OpticsTwinError("xrt is not installed: pip install xrt (a peer to check against)") from error
    raycing._VERBOSITY_ = 0
    return raycing, roes, rapertures, rscreens, rsources


# --- surfaces, as xrt sees them: a height z(x, y) and its normal in the element's local frame ---------


def _torus_z(x, y, R, r):
    """The exact torus' height (mm), written plainly (not the twin's cancellation-free form)."""
    a = R - r + np.sqrt(np.maximum(r * r - x * x, 0.0))
    return R - np.sqrt(np.maximum(a * a - y * y, 0.0))


def _torus_n(x, y, R, r):
    s = np.sqrt(np.maximum(r * r - x * x, 1e-300))
    a = R - r + s
    q = np.sqrt(np.maximum(a * a - y * y, 1e-300))
    gx, gy = a * x / (q * s), y / q
    norm = np.sqrt(1.0 + gx * gx + gy * gy)
    return [-gx / norm, -gy / norm, 1.0 / norm]


def _foci(p, q, theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([0.0, -p * c, p * s]), np.array([0.0, q * c, q * s])


def _ellipse_z(x, y, p, q, theta, cylinder):
    """Height of the point with |X - F1| + |X - F2| = p + q near z = 0 (x ignored for a cylinder), by
    Newton's method on z from z = 0."""
    f1, f2 = _foci(p, q, theta)
    x = np.zeros_like(y) if cylinder else x
    z = np.zeros_like(y)
    for _ in range(30):
        d1 = np.sqrt(x * x + (y - f1[1]) ** 2 + (z - f1[2]) ** 2)
        d2 = np.sqrt(x * x + (y - f2[1]) ** 2 + (z - f2[2]) ** 2)
        g = d1 + d2 - (p + q)
        dg = (z - f1[2]) / d1 + (z - f2[2]) / d2
        step = g / dg
        z = z - step
        if np.max(np.abs(step)) < 1e-15:
            break
    return z


def _ellipse_n(x, y, p, q, theta, cylinder):
    f1, f2 = _foci(p, q, theta)
    z = _ellipse_z(x, y, p, q, theta, cylinder)
    xx = np.zeros_like(y) if cylinder else x
    point = np.stack([xx, y, z])
    u1 = point - f1[:, None]
    u2 = point - f2[:, None]
    n = -(u1 / np.linalg.norm(u1, axis=0) + u2 / np.linalg.norm(u2, axis=0))
    n /= np.linalg.norm(n, axis=0)
    return [n[0], n[1], n[2]]


def _parabola_z(x, y, distance, theta, collimating):
    """Height of the point whose distance to the focus equals its distance to the directrix plane."""
    c, s = math.cos(theta), math.sin(theta)
    focus = np.array([0.0, -distance * c, distance * s]) if collimating else np.array([0.0, distance * c, distance * s])
    w = np.array([0.0, c, s]) if collimating else np.array([0.0, -c, s])  # the parallel beam's direction
    offset = distance - (-focus) @ w  # |X - F| - (X - F).w at the pole
    z = np.zeros_like(y)
    for _ in range(30):
        v = np.stack([x - focus[0], y - focus[1], z - focus[2]])
        dist = np.linalg.norm(v, axis=0)
        g = dist - (w[:, None] * v).sum(0) - offset
        dg = v[2] / dist - w[2]
        step = g / dg
        z = z - step
        if np.max(np.abs(step)) < 1e-15:
            break
    return z


def _surface_oe_class(roes):
    class TwinSurfaceOE(roes.OE):
        """An xrt OE whose height and normal are given functions of local (x, y)."""

        def __init__(self, *args, height=None, normal=None, **kwargs):
            self._height, self._normal = height, normal
            super().__init__(*args, **kwargs)

        def local_z(self, x, y):
            return self._height(np.asarray(x, float), np.asarray(y, float))

        def local_n(self, x, y):
            return self._normal(np.asarray(x, float), np.asarray(y, float))

    return TwinSurfaceOE


def _numeric_normal(height):
    def normal(x, y, h=1e-5):
        gx = (height(x + h, y) - height(x - h, y)) / (2 * h)
        gy = (height(x, y + h) - height(x, y - h)) / (2 * h)
        norm = np.sqrt(1 + gx * gx + gy * gy)
        return [-gx / norm, -gy / norm, 1 / norm]

    return normal


def surface_functions(surface, height_error=None):
    """(height, normal) of a twin surface, as functions of local (x, y) mm, for xrt; ``height_error``
    (x, y) -> (h, dh/dx, dh/dy) adds a figure error (its heights and slopes are the profile's spline)."""
    if isinstance(surface, Toroid):
        R, r = float(surface.R), float(surface.r)
        height, normal = (lambda x, y: _torus_z(x, y, R, r)), (lambda x, y: _torus_n(x, y, R, r))
    elif isinstance(surface, Ellipsoid):  # EllipticCylinder is one
        p, q, theta = float(surface.p), float(surface.q), math.radians(surface.theta)
        cyl = isinstance(surface, EllipticCylinder)
        height = lambda x, y: _ellipse_z(x, y, p, q, theta, cyl)  # noqa: E731
        normal = lambda x, y: _ellipse_n(x, y, p, q, theta, cyl)  # noqa: E731
    elif isinstance(surface, Paraboloidal):
        collimating = surface.p is not None
        distance = float(surface.p if collimating else surface.q)
        theta = math.radians(surface.theta)
        height = lambda x, y: _parabola_z(x, y, distance, theta, collimating)  # noqa: E731
        normal = _numeric_normal(height)
    elif isinstance(surface, Plane):
        height, normal = (lambda x, y: np.zeros_like(y)), (lambda x, y: [0 * y, 0 * y, 0 * y + 1])
    else:
        raise OpticsTwinError(f"no xrt counterpart for a {surface.type_name} surface in this comparison")
    if height_error is None:
        return height, normal

    def distorted(x, y):
        return height(x, y) + height_error(x, y)[0]

    def distorted_normal(x, y):
        n = normal(x, y)
        _, hx, hy = height_error(x, y)
        gx, gy = -n[0] / n[2] + hx, -n[1] / n[2] + hy
        norm = np.sqrt(1 + gx * gx + gy * gy)
        return [-gx / norm, -gy / norm, 1 / norm]

    return distorted, distorted_normal


# --- the beamline in xrt ------------------------------------------------------------------------------


@dataclass
class XrtElement:
    kind: str  # "mirror", "slit"
    obj: object
    name: str


def build_xrt(beamline, dofs: np.ndarray):
    """The beamline at DOF offsets ``dofs`` (D,) (mm, degrees) as xrt objects, and the xrt Screen."""
    raycing, roes, rapertures, rscreens, _ = _xrt()
    surface_oe = _surface_oe_class(roes)
    bl = raycing.BeamLine()
    dofs_t = torch.as_tensor(np.asarray(dofs, float))[None]
    mirror_poses, detector_pose = beamline.poses(dofs_t)
    mirrors = beamline.mirrors_at(dofs_t)
    elements = []
    for k, mirror in enumerate(mirrors):
        pose = mirror_poses[0, k].numpy()
        center = list(TWIN_TO_XRT @ pose[:3])
        rotation = TWIN_TO_XRT @ rotation_matrix(torch.as_tensor(pose[3:])).numpy()
        if mirror.facing < 0:  # the face frame is the local frame with z flipped: xrt sees the face frame
            rotation = rotation @ np.diag([-1.0, 1.0, -1.0])
        surface, height_error = _scalar_surface(mirror.surface)
        if isinstance(surface, Slit):
            hw, hh = 0.5 * _scalar(mirror.aperture.width), 0.5 * _scalar(mirror.aperture.height)
            cx, cy = mirror.aperture.center
            obj = rapertures.RectangularAperture(
                bl,
                mirror.name,
                center=center,
                kind=["left", "right", "bottom", "top"],
                opening=[cx - hw, cx + hw, cy - hh, cy + hh],
                x=list(rotation[:, 0]),
                z=list(rotation[:, 1]),
            )
            elements.append(XrtElement("slit", obj, mirror.name))
            continue
        height, normal = surface_functions(surface, height_error)
        # xrt turns local into global as Rx(pitch) Ry(roll) Rz(yaw) with rotationSequence 'RxRyRz' (it
        # applies the reversed sequence to the coordinates): the twin's own convention, in xrt's frame
        pitch, roll, yaw = (math.radians(a) for a in tilts_from_rotation(rotation))
        ap = mirror.aperture
        hx, hy = ap.half_extent
        cx, cy = ap.center
        obj = surface_oe(
            bl,
            mirror.name,
            center=center,
            pitch=pitch,
            roll=roll,
            yaw=yaw,
            rotationSequence="RxRyRz",
            limPhysX=[cx - hx, cx + hx],
            limPhysY=[cy - hy, cy + hy],
            height=height,
            normal=normal,
        )
        elements.append(XrtElement("mirror", obj, mirror.name))
    pose = detector_pose[0].numpy()
    rotation = TWIN_TO_XRT @ rotation_matrix(torch.as_tensor(pose[3:])).numpy()
    screen = rscreens.Screen(
        bl, "screen", center=list(TWIN_TO_XRT @ pose[:3]), x=list(rotation[:, 0]), z=list(rotation[:, 1])
    )
    return bl, elements, screen


def _scalar(value):
    return float(value[0]) if isinstance(value, torch.Tensor) else float(value)


def _scalar_surface(surface):
    """The surface with its shape numbers as floats, and its height error (a function of local x, y, mm)
    when it carries one (None otherwise)."""
    base = getattr(surface, "base", None)
    if base is not None:  # a mirror with a height error: its base surface, and the error as a function
        error = surface.error

        def height_error(x, y):
            xt = torch.as_tensor(np.asarray(x, float)).reshape(1, -1)
            yt = torch.as_tensor(np.asarray(y, float)).reshape(1, -1)
            return tuple(v[0].numpy().reshape(np.shape(x)) for v in error.height(xt, yt))

        return _scalar_surface(base)[0], height_error
    values = {name: _scalar(getattr(surface, name)) for name in surface.shape()}
    return (surface.with_shape(**values) if values else surface), None


def trace_xrt(beamline, dofs, origins: np.ndarray, directions: np.ndarray):
    """Trace rays (3, N) (twin frame, mm) through the xrt rebuild: per element the global hit points
    (N, 3) and leaving directions (N, 3) in the twin's frame, the index of the element that lost each
    ray (-1: none; len(elements) for the detector), and the detector's local (u, v) (mm)."""
    raycing, _, _, _, rsources = _xrt()
    _, elements, screen = build_xrt(beamline, dofs)
    n = origins.shape[1]
    beam = rsources.Beam(nrays=n)
    o, d = TWIN_TO_XRT @ origins, TWIN_TO_XRT @ directions
    beam.x[:], beam.y[:], beam.z[:] = o
    beam.a[:], beam.b[:], beam.c[:] = d
    beam.state[:] = 1
    beam.E[:] = 9000.0
    lost = np.full(n, -1)
    hits, leaving = [], []
    for k, element in enumerate(elements):
        if element.kind == "slit":
            beam_global, _ = element.obj.propagate(beam, needNewGlobal=True)
            new = beam_global
        else:
            new, _ = element.obj.reflect(beam)
        bad = (new.state != 1) & (lost < 0)
        lost[bad] = k
        hits.append((TWIN_TO_XRT.T @ np.stack([new.x, new.y, new.z])).T)
        leaving.append((TWIN_TO_XRT.T @ np.stack([new.a, new.b, new.c])).T)
        beam = new
        beam.state[lost >= 0] = -1
    local = screen.expose(beam)
    u, v = local.x.copy(), local.z.copy()
    off = (np.abs(u) > 0.5 * beamline.detector.width) | (np.abs(v) > 0.5 * beamline.detector.height)
    lost[(lost < 0) & off] = len(elements)
    return hits, leaving, lost, (u, v)


def trace_twin(beamline, dofs, n_rays: int, seed: int | None):
    """The twin's trace of the same rays: source rays (3, N), per-element hit points and leaving
    directions (N, 3), lost indices (as :func:`trace_xrt`) and the detector's (u, v)."""
    origins, directions = beamline.rays(n_rays, seed)
    result = beamline.trace(np.asarray(dofs, float)[None], n_rays=n_rays, seed=seed, paths=True)
    points = result.paths[0].numpy()  # (N, K + 2, 3): source, each element, the detector
    k_all = len(beamline.mirrors)
    hits = [points[:, k + 1] for k in range(k_all)]
    leaving = [result.directions[0, :, k + 1].numpy() for k in range(k_all)]
    lost = result.lost_at[0].numpy().copy()
    return origins.numpy(), directions.numpy(), hits, leaving, lost, (result.u[0].numpy(), result.v[0].numpy())


@dataclass
class Agreement:
    """Worst and median differences over the rays both tracers carried, per element and at the detector."""

    names: list[str]
    hit_max: list[float]
    hit_median: list[float]
    direction_max: list[float]
    detector_max: float
    detector_median: float
    same_fate: float  # fraction of rays lost at the same element (or arriving) in both
    rays: int


def compare(beamline, dofs, n_rays: int = 2000, seed: int | None = 0) -> Agreement:
    """The twin and xrt on the same ``n_rays`` rays at DOF offsets ``dofs`` (D,) mm and degrees."""
    origins, directions, hits, leaving, lost, (u, v) = trace_twin(beamline, dofs, n_rays, seed)
    x_hits, x_leaving, x_lost, (xu, xv) = trace_xrt(beamline, dofs, origins, directions)
    names = [m.name for m in beamline.mirrors]
    hit_max, hit_median, direction_max = [], [], []
    for k in range(len(names)):
        both = ((lost < 0) | (lost > k)) & ((x_lost < 0) | (x_lost > k))
        if not both.any():
            hit_max.append(float("nan"))
            hit_median.append(float("nan"))
            direction_max.append(float("nan"))
            continue
        dh = np.linalg.norm(hits[k][both] - x_hits[k][both], axis=1)
        dd = np.linalg.norm(leaving[k][both] - x_leaving[k][both], axis=1)
        hit_max.append(float(dh.max()))
        hit_median.append(float(np.median(dh)))
        direction_max.append(float(dd.max()))
    arrived = (lost < 0) & (x_lost < 0)
    dd = np.hypot(u[arrived] - xu[arrived], v[arrived] - xv[arrived]) if arrived.any() else np.array([np.nan])
    return Agreement(
        names,
        hit_max,
        hit_median,
        direction_max,
        float(dd.max()),
        float(np.median(dd)),
        float((lost == x_lost).mean()),
        n_rays,
    )


def random_settings(beamline, count: int, seed: int = 0) -> np.ndarray:
    """``count`` DOF vectors uniform over the file's ranges (mm, degrees), seeded; the first is nominal."""
    low, high = beamline.dof_bounds
    rng = np.random.default_rng(seed)
    return np.vstack([np.zeros(len(low)), rng.uniform(low, high, (count, len(low)))])


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("beamlines", nargs="*", default=list(EXAMPLES), help="beamline YAML files")
    parser.add_argument("--settings", type=int, default=50, help="random DOF settings beside the nominal one")
    parser.add_argument("--rays", type=int, default=2000, help="rays per setting")
    parser.add_argument("--seed", type=int, default=0, help="seed of the settings and of the rays")
    parser.add_argument(
        "--blop-widths",
        metavar="FOLDER",
        help="instead: the spot widths of kb_blop.yaml against each bender, beside blop's own xrt model "
        "(xrt's ToroidMirror), written to FOLDER/blop_widths.{md,png}",
    )
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        _xrt()
        if args.blop_widths:
            return write_blop_widths(Path(args.blop_widths), args.rays * 10, args.seed)
        for path in args.beamlines:
            beamline = optics_twin.load(path)
            start = time.perf_counter()
            results = [
                compare(beamline, s, args.rays, args.seed) for s in random_settings(beamline, args.settings, args.seed)
            ]
            wall = time.perf_counter() - start
            print(f"\n{beamline.name} ({path}): {len(results)} settings x {args.rays} rays, {wall:.0f} s")
            print(f"{'element':>12} {'hit max (mm)':>14} {'hit median':>12} {'direction max (rad)':>20}")
            for k, name in enumerate(results[0].names):
                worst = np.nanmax([r.hit_max[k] for r in results])
                median = np.nanmedian([r.hit_median[k] for r in results])
                turn = np.nanmax([r.direction_max[k] for r in results])
                print(f"{name:>12} {worst:>14.2e} {median:>12.2e} {turn:>20.2e}")
            worst = np.nanmax([r.detector_max for r in results])
            median = np.nanmedian([r.detector_median for r in results])
            print(f"{'detector':>12} {worst:>14.2e} {median:>12.2e}")
            fates = np.mean([r.same_fate for r in results])
            print(f"same fate (lost at the same element, or arrived in both): {fates:.4f} of rays")
    except OpticsTwinError as error:
        return error_exit(error)
    return 0


def blop_model():
    """NSLS-II blop's simulated KB beamline as its tutorial builds it in xrt (src/blop/sim/xrt_kb_model.py):
    xrt's own ToroidMirror (parabolic along the beam), blop's placements and angles."""
    raycing, roes, _, rscreens, _ = _xrt()
    bl = raycing.BeamLine()
    m1 = roes.ToroidMirror(
        bl, "m1", center=[0, 10000, 0], pitch="5deg", limPhysX=[-20, 20], limPhysY=[-150, 150], R=38245, r=1e8
    )
    m2 = roes.ToroidMirror(
        bl,
        "m2",
        center=[0, 11000, 1000 * math.tan(math.radians(10))],  # blop's "auto": the beam's height there
        pitch="5deg",
        yaw="10deg",
        positionRoll="90deg",
        rotationSequence="RyRxRz",
        limPhysX=[-20, 20],
        limPhysY=[-150, 150],
        R=21035,
        r=1e8,
    )
    screen = rscreens.Screen(bl, "screen", center=[164.87347936545572, 11935, 343.73164815693235])
    return m1, m2, screen


def blop_widths(radii, n_rays: int = 20000, seed: int = 0):
    """Spot 2-sigma half-widths (mm) on blop's screen for each (R1, R2) (mm), in the twin's kb_blop.yaml and
    in blop's own xrt model, on the same source rays: rows (R1, R2, a_twin, b_twin, a_xrt, b_xrt)."""
    _, _, _, _, rsources = _xrt()
    beamline = optics_twin.load("beamlines/kb_blop.yaml")
    nominal = np.array([beamline.dofs[0].nominal, beamline.dofs[1].nominal])
    origins, directions = (t.numpy() for t in beamline.rays(n_rays, seed))
    m1, m2, screen = blop_model()
    rows = []
    for r1, r2 in radii:
        states, _ = beamline.state(np.array([[r1, r2]]) - nominal, n_rays=n_rays, seed=seed)
        m1.R, m2.R = r1, r2
        beam = rsources.Beam(nrays=n_rays)
        beam.x[:], beam.y[:], beam.z[:] = TWIN_TO_XRT @ origins
        beam.a[:], beam.b[:], beam.c[:] = TWIN_TO_XRT @ directions
        beam.state[:] = 1
        beam.E[:] = 9000.0
        after_m1, _ = m1.reflect(beam)
        after_m2, _ = m2.reflect(after_m1)
        local = screen.expose(after_m2)
        good = (local.state == 1) & (np.abs(local.x) <= 0.6) & (np.abs(local.z) <= 0.45)
        a_xrt, b_xrt = 2 * local.x[good].std(), 2 * local.z[good].std()
        rows.append((r1, r2, states[0, 2], states[0, 3], a_xrt, b_xrt))
    return np.array(rows)


def write_blop_widths(out: Path, n_rays: int, seed: int) -> int:
    """Sweep each bender over blop's tutorial range with the other at the file's value; write the twin's
    and xrt's (blop's model) 2-sigma widths side by side (mm) as a table and a plot."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    r1s, r2s = np.linspace(25_000, 45_000, 11), np.linspace(15_000, 35_000, 11)
    vertical = blop_widths([(r, 21_035.0) for r in r1s], n_rays, seed)
    horizontal = blop_widths([(38_245.0, r) for r in r2s], n_rays, seed)
    lines = [
        "| R1 (mm) | R2 (mm) | a twin | a xrt | b twin | b xrt | max difference (mm) |",
        "|---|---|---|---|---|---|---|",
    ]
    worst = 0.0
    for row in np.vstack([vertical, horizontal]):
        diff = max(abs(row[2] - row[4]), abs(row[3] - row[5]))
        worst = max(worst, diff)
        lines.append(
            f"| {row[0]:.0f} | {row[1]:.0f} | {row[2]:.5f} | {row[4]:.5f} | {row[3]:.5f} | {row[5]:.5f} | {diff:.1e} |"
        )
    (out / "blop_widths.md").write_text("\n".join(lines) + "\n")
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, rows, k, label in (
        (axes[0], vertical, 0, "R1 (vertical bender, mm)"),
        (axes[1], horizontal, 1, "R2 (horizontal bender, mm)"),
    ):
        ax.plot(rows[:, k], rows[:, 2], "o-", label="a, twin")
        ax.plot(rows[:, k], rows[:, 4], "x--", label="a, xrt (blop's model)")
        ax.plot(rows[:, k], rows[:, 3], "o-", label="b, twin")
        ax.plot(rows[:, k], rows[:, 5], "x--", label="b, xrt (blop's model)")
        ax.set_xlabel(label)
        ax.set_ylabel("2-sigma half-width on the screen (mm)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(
        f"blop's KB beamline: spot widths against each bender ({n_rays} rays; largest difference {worst:.1e} mm)"
    )
    fig.tight_layout()
    fig.savefig(out / "blop_widths.png", dpi=120)
    print(f"largest difference of a width, twin against blop's xrt model: {worst:.2e} mm")
    print(f"wrote {out / 'blop_widths.md'}, {out / 'blop_widths.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
