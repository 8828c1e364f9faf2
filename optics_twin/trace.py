"""Trace a beamline and print the detector spot: ``python -m optics_twin.trace beamlines/system1.yaml``.

Options (lengths mm, angles degrees):
  --set ELEMENT.FIELD=VALUE   move one pose number of any element or the detector by VALUE
                              (offset from nominal; repeatable), e.g. --set m1.tilt_x=0.05
  --rays N                    rays to launch (default: the YAML's ``rays``)
  --seed S                    random rays with this seed instead of the deterministic pattern
  --json                      print one JSON object instead of the table
  --rerun                     open the ray paths, mirrors and detector in the Rerun viewer
  --save FILE.rrd             write them to a Rerun recording instead (``rerun FILE.rrd`` opens it)
  --max-rays N                rays drawn in the recording (default 200)
  --float32, --device         precision and torch device
  --sensitivity               how every adjustable DOF moves the state there (mm/mm, mm/deg)

Exit status: 0 on success (a lost beam is a result, reported as such), 2 on a bad file or option.
"""

from __future__ import annotations

import argparse
import json
import sys

import torch

from optics_twin import cli
from optics_twin.beamline import Beamline, load
from optics_twin.camera import IMAGE_RAYS
from optics_twin.errors import OpticsTwinError, UsageError, error_exit
from optics_twin.schema import MAX_RAYS, BeamlineError


def parse_settings(items: list[str]) -> dict[str, float]:
    """``["m1.tilt_x=0.05", ...]`` into ``{"m1.tilt_x": 0.05}``; raises BeamlineError on bad syntax."""
    settings: dict[str, float] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or "." not in key:
            raise UsageError(f"--set {item!r}: expected ELEMENT.FIELD=VALUE, e.g. m1.tilt_x=0.05")
        try:
            settings[key.strip()] = settings.get(key.strip(), 0.0) + float(value)
        except ValueError:
            raise UsageError(f"--set {item!r}: {value!r} is not a number") from None
    return settings


def spot_report(
    beamline: Beamline, settings: dict[str, float], n_rays=None, seed=None, dtype=torch.float64, device=None
) -> dict:
    """Trace one configuration and describe its spot as a JSON-ready dict (mm, degrees)."""
    offsets = beamline.offsets_from_settings(settings)
    spot = beamline.spot(offsets=offsets, n_rays=n_rays, seed=seed, dtype=dtype, device=device)
    stats = spot.stats
    valid = bool(stats.valid[0])
    arrived = int(stats.arrived[0])
    return {
        "beamline": beamline.name,
        "file": beamline.path,
        "settings": settings,
        "state": [float(x) for x in stats.state[0]] if valid else None,
        "ellipse": (
            {"major": float(stats.major[0]), "minor": float(stats.minor[0]), "angle_deg": float(stats.angle_deg[0])}
            if valid
            else None
        ),
        "rays": {"launched": spot.launched, "arrived": arrived, "min_for_spot": beamline.min_arrived(spot.launched)},
        "lost": {name: int(count[0]) for name, count in spot.lost.items()},
        "lost_why": spot.result.lost_reasons(beamline.element_names),
        "beam_lost": not valid,
        "sensor": {"facing": beamline.spec.detector.facing, "lit_side": spot.result.lit_side()},
        "units": {"length": "mm", "angle": "deg"},
    }


def _print_table(report: dict) -> None:
    from rich.console import Console
    from rich.markup import escape  # names and paths are the user's text, never markup
    from rich.table import Table

    console = Console()
    title = escape(f"{report['beamline']}  ({report['file']})")
    if report["settings"]:
        title += "  " + " ".join(f"{k}={v:+g}" for k, v in report["settings"].items())
    table = Table(title=title, show_header=True)
    table.add_column("quantity")
    table.add_column("value", justify="right")
    table.add_column("unit")
    rays = report["rays"]
    if report["beam_lost"]:
        table.add_row("[bold red]beam lost[/]", f"{rays['arrived']} < {rays['min_for_spot']} rays", "")
    else:
        for name, value in zip(("cx", "cy", "a", "b"), report["state"], strict=True):
            table.add_row(name, f"{value:+.5f}", "mm")
        ellipse = report["ellipse"]
        table.add_row("major", f"{ellipse['major']:.5f}", "mm")
        table.add_row("minor", f"{ellipse['minor']:.5f}", "mm")
        table.add_row("angle", f"{ellipse['angle_deg']:+.2f}", "deg")
    table.add_row("rays arrived", f"{rays['arrived']} / {rays['launched']}", "")
    for name, count in report["lost"].items():
        if count:
            why = ", ".join(f"{n} {reason}" for reason, n in report.get("lost_why", {}).get(name, {}).items())
            table.add_row(escape(f"lost at {name}"), escape(f"{count} ({why})" if why else str(count)), "rays")
    sensor = report["sensor"]
    if sensor["lit_side"] and not sensor["facing"]:  # a two-sided detector: which side the light reached
        table.add_row("light arrives", f"on the sensor's {sensor['lit_side']} side (no 'facing': both count)", "")
    console.print(table)


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = cli.Parser(prog="python -m optics_twin.trace", description=__doc__.split("\n\n")[0])
    parser.add_argument("beamline", help="beamline YAML file")
    cli.add_settings_option(parser)
    parser.add_argument(
        "--rays", type=cli.int_range(16, MAX_RAYS), default=None, help="number of rays (default: the YAML's)"
    )
    parser.add_argument("--seed", type=cli.seed, default=None, help="random rays with this seed (default: Sobol)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--float32", action="store_true", help="trace in float32 (default float64)")
    parser.add_argument("--device", type=cli.device, default="cpu", help="torch device, e.g. cpu or cuda")
    parser.add_argument("--rerun", action="store_true", help="spawn the Rerun viewer with the ray paths")
    parser.add_argument(
        "--save",
        type=cli.output_file_of(".rrd"),
        metavar="FILE.rrd",
        help="write a Rerun recording (never spawns a viewer)",
    )
    parser.add_argument("--max-rays", type=cli.positive_int, default=200, help="rays drawn in the recording")
    parser.add_argument(
        "--frame",
        type=cli.output_file_of(".png", ".tiff", ".tif", ".npy"),
        metavar="FILE",
        help="write the simulated camera image (default camera noise): .png, .tiff or .npy (12-bit counts)",
    )
    parser.add_argument(
        "--sensitivity",
        action="store_true",
        help="print how every adjustable DOF moves the state (mm per mm or per degree) at this configuration",
    )
    return parser


def write_frame(
    beamline: Beamline, settings: dict[str, float], path: str, seed: int | None = None, n_rays: int | None = None
) -> None:
    """The camera image of this configuration (optics_twin.camera, default noise) as PNG, TIFF or .npy, traced
    with ``n_rays`` rays (default :data:`~optics_twin.camera.IMAGE_RAYS`: a smooth frame, not the file's dots)."""
    import numpy as np

    from optics_twin.camera import CameraModel, Grid, render

    if not beamline.spec.detector.pixels:
        raise BeamlineError(f"{beamline.path}: detector, field 'pixels': needed for a camera frame")
    spot = beamline.spot(offsets=beamline.offsets_from_settings(settings), n_rays=n_rays or IMAGE_RAYS, seed=seed)
    arrived = spot.result.arrived[0].numpy()
    grid = Grid(beamline.detector.width, beamline.detector.height, *beamline.spec.detector.pixels)
    image = render(
        spot.result.u[0].numpy()[arrived],
        spot.result.v[0].numpy()[arrived],
        grid,
        CameraModel.default(),
        np.random.default_rng(seed),
        launched=spot.launched,
    )
    if path.endswith(".npy"):
        np.save(path, image.astype(np.uint16))
    elif path.lower().endswith((".png", ".tif", ".tiff")):
        import matplotlib.image

        matplotlib.image.imsave(path, image[::-1], cmap="gray", vmin=0, vmax=4095, origin="upper")
    else:
        raise UsageError(f"--frame {path}: give a .png, .tiff or .npy file")


def sensitivity(
    beamline: Beamline, settings: dict[str, float], n_rays: int | None = None, seed: int | None = None
) -> dict:
    """d state / d DOF (mm per mm, mm per degree) of every adjustable DOF, by autograd, at ``settings``,
    traced with ``n_rays`` rays (default the file's) drawn as ``seed`` says (default Sobol)."""
    offsets = beamline.offsets_from_settings(settings)
    dofs = torch.zeros(1, len(beamline.dofs), dtype=torch.float64, requires_grad=True)
    stats = beamline.spot(dofs, offsets=offsets, n_rays=n_rays, seed=seed).stats
    if not bool(stats.valid[0]):
        raise UsageError(f"{beamline.path}: the beam is lost at this configuration: no sensitivities")
    rows = [torch.autograd.grad(stats.state[0, c], dofs, retain_graph=c < 3)[0][0] for c in range(4)]
    jac = torch.stack(rows).numpy()
    return {
        d.name: {"unit": f"mm/{d.unit}", **dict(zip(("cx", "cy", "a", "b"), jac[:, j].tolist(), strict=True))}
        for j, d in enumerate(beamline.dofs)
    }


def recorder(name: str = "rerun"):
    """The trace recorder a viewer package registers (entry point group ``optics_twin.recorders``; the
    project's own is ``viz.rerun_log:record_trace``): the core names no viewer, so it imports none."""
    from importlib.metadata import entry_points

    for entry in entry_points(group="optics_twin.recorders"):
        if entry.name == name:
            return entry.load()
    raise UsageError(
        f"--rerun and --save need a {name!r} recorder, which a viewer package registers (the project's viz, "
        "installed with it: pip install -e .)"
    )


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        beamline = load(args.beamline)
        if args.sensitivity:
            table = sensitivity(beamline, parse_settings(args.settings), n_rays=args.rays, seed=args.seed)
            if args.json:
                print(json.dumps(table))
            else:
                print(f"{beamline.name}: how each DOF moves the state at this configuration")
                print(f"{'dof':>14} {'unit':>8} {'cx':>9} {'cy':>9} {'a':>9} {'b':>9}")
                for name, row in table.items():
                    print(f"{name:>14} {row['unit']:>8} " + " ".join(f"{row[k]:+9.4f}" for k in ("cx", "cy", "a", "b")))
            return 0
        report = spot_report(
            beamline,
            parse_settings(args.settings),
            n_rays=args.rays,
            seed=args.seed,
            dtype=torch.float32 if args.float32 else torch.float64,
            device=args.device,
        )
        if args.rerun or args.save:
            record_trace = recorder()
            record_trace(
                beamline,
                beamline.offsets_from_settings(parse_settings(args.settings)),
                n_rays=args.rays,
                seed=args.seed,
                save=args.save,
                spawn=args.rerun and not args.save,
                max_rays=args.max_rays,
            )
            if args.save:
                print(f"wrote the Rerun recording {args.save} (open it with: rerun {args.save})", file=sys.stderr)
        if args.frame:
            write_frame(beamline, parse_settings(args.settings), args.frame, args.seed, args.rays)
            rays = args.rays or IMAGE_RAYS
            print(f"wrote the camera frame {args.frame} ({rays} rays, default camera noise)", file=sys.stderr)
    except OpticsTwinError as error:
        return error_exit(error)
    if args.json:
        print(json.dumps(report))
    else:
        _print_table(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
