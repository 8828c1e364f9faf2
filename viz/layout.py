"""A static picture of a beamline: top and side views of mirrors and rays, and the detector spot.

    python -m viz.layout beamlines/system1.yaml --png layout.png [--set m1.tilt_x=0.1] [--max-rays 60]

Top view: global x against z; side view: global y against z (mm), each zoomed to the beam and the
optics (a view more than six times longer than wide is stretched, and its axis says "not to scale").
Where the optics sit at the end of a long drift (an X-ray beamline), a second row shows their region
alone, stretched across the beam, so that a mirror at 3 mrad is seen to deflect it; a micrometre
spot is drawn in um.
Mirrors are drawn as the outline of their real surface within the aperture, named without two names
overlapping; rays are coloured by fate (green arrived, orange lost). The third panel is the detector
zoomed to the spot (mm), with the hits and the 2-sigma ellipse, and the whole sensor in an inset.
"""

from __future__ import annotations

import sys

import matplotlib.pyplot as plt
import numpy as np
import torch
from scipy.spatial import ConvexHull, QhullError

from optics_twin import cli
from optics_twin.beamline import Beamline, load
from optics_twin.errors import OpticsTwinError, error_exit
from optics_twin.pose import rotation_matrix
from optics_twin.trace import parse_settings
from viz.meshes import detector_mesh, mirror_mesh, optics_window
from viz.rerun_log import ray_strips


def _placed(vertices: np.ndarray, pose: np.ndarray) -> np.ndarray:
    rotation = rotation_matrix(torch.as_tensor(pose[3:6])).numpy()
    return vertices @ rotation.T + pose[:3]


def _outline(points: np.ndarray) -> np.ndarray:
    """The outline of a mirror seen in one view: the convex hull of its projected surface points (2-D),
    or the segment between its two extreme points when it is seen edge-on."""
    try:
        hull = ConvexHull(points)
        if hull.volume > 1e-9 * max(np.ptp(points, axis=0).max(), 1.0) ** 2:
            return points[np.r_[hull.vertices, hull.vertices[:1]]]
    except QhullError:
        pass
    direction = points - points.mean(0)
    _, _, vt = np.linalg.svd(direction, full_matrices=False)
    along = direction @ vt[0]
    return points[[along.argmin(), along.argmax()]]


def _bounds(chunks: list[np.ndarray], margin: float = 0.06) -> tuple[tuple[float, float], tuple[float, float]]:
    """Limits (horizontal, vertical) that hold every point, with a relative margin."""
    points = np.concatenate(chunks)
    low, high = points.min(0), points.max(0)
    pad = margin * np.maximum(high - low, 1.0)
    return (low[0] - pad[0], high[0] + pad[0]), (low[1] - pad[1], high[1] + pad[1])


def _place_labels(ax, labels: list[tuple[str, np.ndarray, str]]) -> None:
    """Name each element next to its point without two names overlapping: each label takes the first
    of the positions around its point (three rings of eight) whose box is free of the labels placed
    before it. Call it once the axes' limits and the figure's layout are final."""
    ring = [(6, 6), (6, -14), (-6, 6), (-6, -14), (0, 14), (0, -22), (14, -4), (-14, -4)]
    offsets = ring + [(2 * dx, 2 * dy) for dx, dy in ring] + [(3 * dx, 3 * dy) for dx, dy in ring]
    renderer = ax.figure.canvas.get_renderer()
    placed: list = []
    for text, point, color in labels:
        for dx, dy in offsets:
            note = ax.annotate(
                text,
                tuple(point),
                textcoords="offset points",
                xytext=(dx, dy),
                ha="left" if dx >= 0 else "right",
                fontsize=9,
                color=color,
                bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8},
            )
            box = note.get_window_extent(renderer)
            if not any(box.overlaps(other) for other in placed):
                break
            note.remove()
        else:  # every position taken: keep the first, it still names its element
            note = ax.annotate(
                text, tuple(point), textcoords="offset points", xytext=offsets[0], fontsize=9, color=color
            )
            box = note.get_window_extent(renderer)
        placed.append(box)


def _spot_panel(ax, beamline: Beamline, spot) -> None:
    """The detector zoomed to the spot (hits and the 2-sigma ellipse), the whole sensor in an inset."""
    arrived = spot.result.arrived[0].numpy()
    stats = spot.stats
    major = float(stats.major[0]) if bool(stats.valid[0]) else 1.0
    # a micrometre spot (an X-ray focus) is drawn and labelled in um, everything else in mm
    scale, unit = (1e3, "um") if major < 0.025 else (1.0, "mm")
    u, v = spot.result.u[0].numpy()[arrived] * scale, spot.result.v[0].numpy()[arrived] * scale
    w, h = beamline.detector.width * scale, beamline.detector.height * scale
    sensor = plt.Rectangle((-w / 2, -h / 2), w, h, fill=False, color="tab:blue")
    ax.add_patch(sensor)
    ax.plot(u, v, ".", ms=1.5, color="tab:green", alpha=0.5)
    ax.set_aspect("equal")
    ax.set_xlabel(f"detector x ({unit})")
    ax.set_ylabel(f"detector y ({unit})")
    if not bool(stats.valid[0]):
        ax.set_title("detector: beam lost", color="tab:red")
        ax.set_xlim(-w / 2 * 1.05, w / 2 * 1.05)
        ax.set_ylim(-h / 2 * 1.05, h / 2 * 1.05)
        return
    t = np.linspace(0, 2 * np.pi, 100)
    c, s = np.cos(np.radians(float(stats.angle_deg[0]))), np.sin(np.radians(float(stats.angle_deg[0])))
    ex, ey = float(stats.major[0]) * scale * np.cos(t), float(stats.minor[0]) * scale * np.sin(t)
    cx, cy, a, b = (scale * v for v in stats.state[0].tolist())
    ax.plot(cx + c * ex - s * ey, cy + s * ex + c * ey, color="goldenrod", lw=1.5)
    ax.plot([cx], [cy], "+", color="goldenrod", ms=8)
    half = max(2.0 * major * scale, 0.02 * (scale if unit == "mm" else 0.1))  # the spot fills the middle
    ax.set_xlim(cx - half, cx + half)
    ax.set_ylim(cy - half, cy + half)
    digits = 2 if unit == "um" else 3
    ax.set_title(
        f"detector spot ({unit})\nc = ({cx:+.{digits}f}, {cy:+.{digits}f}), a = {a:.{digits}f}, b = {b:.{digits}f}",
        fontsize=9,
    )
    inset = ax.inset_axes([0.68, 0.68, 0.3, 0.3 * h / w if w >= h else 0.3])
    inset.add_patch(plt.Rectangle((-w / 2, -h / 2), w, h, fill=False, color="tab:blue"))
    inset.plot([cx], [cy], "o", color="goldenrod", ms=3)
    inset.set_xlim(-w / 2, w / 2)
    inset.set_ylim(-h / 2, h / 2)
    inset.set_xticks([])
    inset.set_yticks([])
    inset.set_title(f"sensor {w:g} x {h:g}", fontsize=7)


def _view(ax, beamline, strips, mirrors, detector, source, axis: int, label: str, window=None):
    """One projection (global ``axis`` against z) of rays, mirror outlines and the sensor; with ``window``
    (z limits, mm) only what lies in it sets the limits, stretched across: where a grazing mirror is seen
    to deflect the beam. Returns the labels to place once the layout is final."""
    seen = [] if window is not None else [source[None, [2, axis]]]

    def keep(points):
        if window is None:
            seen.append(points)
            return
        inside = (points[:, 0] >= window[0]) & (points[:, 0] <= window[1])
        if inside.any():
            seen.append(points[inside])

    for key, batch in strips.items():
        color = "tab:green" if key == "arrived" else "tab:orange"
        for points in batch:
            ax.plot(points[:, 2], points[:, axis], color=color, lw=0.4, alpha=0.6)
            keep(points[:, [2, axis]])
    labels = []
    for mirror, pose in zip(beamline.mirrors, mirrors, strict=True):
        outline = _outline(_placed(mirror_mesh(mirror, resolution=12).vertices, pose)[:, [2, axis]])
        ax.fill(
            outline[:, 0],
            outline[:, 1],
            facecolor="0.85",
            edgecolor="0.3",
            lw=1.2,
            alpha=0.8 if window is None else 0.35,
        )
        if window is None:
            seen.append(outline)
        labels.append((mirror.name, pose[[2, axis]], "black"))
    sensor = _placed(detector_mesh(beamline.detector.width, beamline.detector.height).vertices, detector)
    corners = sensor[[0, 1, 2, 3, 0]][:, [2, axis]]
    ax.plot(corners[:, 0], corners[:, 1], color="tab:blue", lw=1.5)
    keep(corners)
    labels.append((beamline.detector.name, detector[[2, axis]], "tab:blue"))
    if window is None:
        ax.plot(source[2], source[axis], "k*", ms=8)
    horizontal, vertical = _bounds(seen)
    if window is not None:
        horizontal = window
    span = (horizontal[1] - horizontal[0], vertical[1] - vertical[0])
    to_scale = window is None and max(span) / min(span) <= 6  # an equal-aspect view of a long, flat beamline is a line
    if to_scale:  # equal aspect: matplotlib widens the shorter range around what is drawn
        ax.set_aspect("equal", adjustable="datalim")
        ax.margins(0.06)
    else:
        ax.set_xlim(*horizontal)
        ax.set_ylim(*vertical)
    ax.set_xlabel("z (mm)")
    ax.set_ylabel(label if to_scale else f"{label}, not to scale")
    ax.grid(alpha=0.2)
    return labels


def draw(beamline: Beamline, offsets=None, max_rays: int = 60):
    """The figure (top view, side view, detector) for one configuration; for a beamline whose optics sit
    at the end of a long drift (X-ray), a second row shows the optics' region stretched across."""
    scene = beamline.scene(offsets=offsets)
    spot, mirrors, detector = scene.spot, scene.mirror_poses, scene.detector_pose
    strips = ray_strips(beamline, spot, max_rays=max_rays)
    source = np.asarray(beamline.source.position, dtype=float)
    window = optics_window(mirrors, detector, source)
    rows = 1 if window is None else 2
    fig = plt.figure(figsize=(15, 4.8 * rows))
    grid = fig.add_gridspec(rows, 3, width_ratios=[2, 2, 1.2])
    views = [(fig.add_subplot(grid[r, c]), r) for r in range(rows) for c in range(2)]
    spot_ax = fig.add_subplot(grid[:, 2])
    names = []  # per view: (name, point, colour), placed last
    for k, (ax, row) in enumerate(views):
        axis, label = ((0, "x (mm)"), (1, "y (mm)"))[k % 2]
        names.append(_view(ax, beamline, strips, mirrors, detector, source, axis, label, window if row else None))
    views[0][0].set_title(f"{beamline.name}: top view")
    views[1][0].set_title("side view")
    if window is not None:
        views[2][0].set_title("the optics, top (stretched across the beam)")
        views[3][0].set_title("the optics, side (stretched across the beam)")
    _spot_panel(spot_ax, beamline, spot)
    fig.tight_layout()
    fig.canvas.draw()  # fixes the equal-aspect limits, so the labels are measured where they will be
    for (ax, _), labels in zip(views, names, strict=True):
        _place_labels(ax, labels)
    return fig


def build_parser() -> cli.Parser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = cli.Parser(prog="python -m viz.layout", description=__doc__.split("\n\n")[0])
    parser.add_argument("beamline", help="beamline YAML file")
    parser.add_argument(
        "--png", required=True, type=cli.output_file_of(".png", ".pdf", ".svg"), help="image file to write"
    )
    cli.add_settings_option(parser)
    parser.add_argument("--max-rays", type=cli.positive_int, default=60, help="rays drawn")
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    plt.switch_backend("Agg")  # a command writes a file; only the command, never an import, picks the backend
    try:
        beamline = load(args.beamline)
        fig = draw(beamline, beamline.offsets_from_settings(parse_settings(args.settings)), args.max_rays)
    except OpticsTwinError as error:
        return error_exit(error)
    fig.savefig(args.png, dpi=130)
    print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
