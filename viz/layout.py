"""A static picture of a beamline: top and side views of mirrors and rays, and the detector spot.

    python -m viz.layout beamlines/system1.yaml --png layout.png [--set m1.tilt_x=0.1] [--max-rays 60]

Top view: global x against z; side view: global y against z (mm). Mirrors are drawn as the outline of
their real surface within the aperture, with their names; rays are coloured by fate (green arrived,
orange lost). The third panel is the detector (mm) with the hits and the 2-sigma spot ellipse.
"""

from __future__ import annotations

import sys

import matplotlib.pyplot as plt
import numpy as np
import torch

from optics_twin import cli
from optics_twin.beamline import Beamline, load
from optics_twin.pose import rotation_matrix
from optics_twin.schema import BeamlineError
from optics_twin.trace import parse_settings
from viz.meshes import detector_mesh, mirror_mesh
from viz.rerun_log import ray_strips


def _placed(vertices: np.ndarray, pose: np.ndarray) -> np.ndarray:
    rotation = rotation_matrix(torch.as_tensor(pose[3:6])).numpy()
    return vertices @ rotation.T + pose[:3]


def draw(beamline: Beamline, offsets=None, max_rays: int = 60):
    """The figure (top view, side view, detector) for one configuration."""
    spot = beamline.spot(offsets=offsets, paths=True)
    mirrors, detector = (p[0].numpy() for p in beamline.poses(offsets=offsets))
    strips = ray_strips(beamline, spot, max_rays=max_rays)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), gridspec_kw={"width_ratios": [2, 2, 1.2]})
    for ax, (axis, label) in zip(axes[:2], ((0, "x (mm)"), (1, "y (mm)")), strict=True):
        for key, batch in strips.items():
            color = "tab:green" if key == "arrived" else "tab:orange"
            for points in batch:
                ax.plot(points[:, 2], points[:, axis], color=color, lw=0.4, alpha=0.6)
        for mirror, pose in zip(beamline.mirrors, mirrors, strict=True):
            outline = _placed(mirror_mesh(mirror, resolution=12).vertices, pose)
            ax.plot(outline[:, 2], outline[:, axis], ".", color="0.35", ms=1)
            ax.annotate(mirror.name, (pose[2], pose[axis]), textcoords="offset points", xytext=(4, 6), fontsize=9)
        sensor = _placed(detector_mesh(beamline.detector.width, beamline.detector.height).vertices, detector)
        ax.plot(sensor[[0, 1, 2, 3, 0], 2], sensor[[0, 1, 2, 3, 0], axis], color="tab:blue", lw=1.5)
        ax.annotate(
            beamline.detector.name,
            (detector[2], detector[axis]),
            textcoords="offset points",
            xytext=(4, -12),
            fontsize=9,
            color="tab:blue",
        )
        ax.plot(*np.asarray(beamline.source.position)[[2, axis]], "k*", ms=8)
        ax.set_xlabel("z (mm)")
        ax.set_ylabel(label)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.2)
    axes[0].set_title(f"{beamline.name}: top view")
    axes[1].set_title("side view")
    ax = axes[2]
    arrived = spot.result.arrived[0].numpy()
    u, v = spot.result.u[0].numpy()[arrived], spot.result.v[0].numpy()[arrived]
    w, h = beamline.detector.width, beamline.detector.height
    ax.add_patch(plt.Rectangle((-w / 2, -h / 2), w, h, fill=False, color="tab:blue"))
    ax.plot(u, v, ".", ms=1, color="tab:green", alpha=0.5)
    stats = spot.stats
    if bool(stats.valid[0]):
        t = np.linspace(0, 2 * np.pi, 100)
        c, s = np.cos(np.radians(float(stats.angle_deg[0]))), np.sin(np.radians(float(stats.angle_deg[0])))
        ex, ey = float(stats.major[0]) * np.cos(t), float(stats.minor[0]) * np.sin(t)
        cx, cy, a, b = stats.state[0].tolist()
        ax.plot(cx + c * ex - s * ey, cy + s * ex + c * ey, color="goldenrod")
        ax.set_title(f"detector spot (mm)\nc = ({cx:+.3f}, {cy:+.3f}), a = {a:.3f}, b = {b:.3f}", fontsize=9)
    else:
        ax.set_title("detector: beam lost", color="tab:red")
    ax.set_xlim(-w / 2 * 1.05, w / 2 * 1.05)
    ax.set_ylim(-h / 2 * 1.05, h / 2 * 1.05)
    ax.set_aspect("equal")
    ax.set_xlabel("detector x (mm)")
    ax.set_ylabel("detector y (mm)")
    fig.tight_layout()
    return fig


def build_parser() -> cli.Parser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = cli.Parser(prog="python -m viz.layout", description=__doc__.split("\n\n")[0])
    parser.add_argument("beamline", help="beamline YAML file")
    parser.add_argument("--png", required=True, type=cli.output_file, help="image file to write")
    cli.add_settings_option(parser)
    parser.add_argument("--max-rays", type=cli.positive_int, default=60, help="rays drawn")
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    plt.switch_backend("Agg")  # a command writes a file; only the command, never an import, picks the backend
    try:
        beamline = load(args.beamline)
        fig = draw(beamline, beamline.offsets_from_settings(parse_settings(args.settings)), args.max_rays)
    except BeamlineError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    fig.savefig(args.png, dpi=130)
    print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
