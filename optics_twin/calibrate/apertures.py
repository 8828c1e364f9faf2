"""Where the beam is lost: every element's clear aperture fitted to the samples where the data lost it.

A calibrated twin's poses say where the beam goes; whether the camera still sees it depends on how much
of it the mirrors' usable areas and the sensor let through. This module fits those areas: each mirror's
aperture centre (local x, y, mm) and size (its diameter, or width and height, mm), and the sensor's
width and height (mm; the sensor stays centred on the point its readout is measured from). The poses
are not touched.

The fit is differentiable. Every sample is traced once with the apertures opened up, so each ray's
hit point on every element is known whether or not an aperture upstream would stop it. A ray gets through
an element with probability ``sigmoid(-d / softness)``, ``d`` its signed distance outside the aperture's
edge (mm), and through the beamline with the product of those; the beam's *soft arrived fraction* is the
mean over rays. The data's "lost" is modelled as that fraction falling below ``fraction`` (the camera's
threshold), through a logistic of width ``0.02``; the classes are weighted equally (losses are a few
per cent of the samples), and a Gaussian prior (``PriorWidths.translation`` mm for a centre,
``PriorWidths.relative`` of a size, in log) keeps each number near the drawing unless the data say
otherwise. Adam minimises it. The drawing's shape of each aperture is kept unless ``shapes`` names
another (``{"m5": "rectangle"}``: a round 25.4 mm mirror starts as a 25.4 mm square).

Afterwards :func:`~optics_twin.calibrate.lost_threshold.fit_lost_threshold` refits the camera's
threshold on the fitted apertures under its false-alarm cap, on the same training rows.
"""

from __future__ import annotations

import datetime
import time
from dataclasses import dataclass, field

import numpy as np
import torch

from optics_twin.beamline import Beamline
from optics_twin.calibrate.model import PriorWidths
from optics_twin.errors import UsageError
from optics_twin.pose import pose_to_frame, to_local
from optics_twin.reference import Dataset
from optics_twin.schema import parse_beamline

SHAPES = ("circle", "rectangle")
FAR = 1e6  # mm: where a ray that never reached an element "hits" it (always outside)


@dataclass(frozen=True)
class ApertureSettings:
    """How the fit runs: ``rays`` per sample, Adam ``steps`` at learning rate ``lr`` (on the dimensionless
    parameters), ``softness`` of an aperture's edge (mm), the camera's ``fraction`` the losses are fitted
    under, how far the apertures are ``opened`` for the footprints (a factor), the ray subset's ``seed``."""

    rays: int = 1024
    steps: int = 300
    lr: float = 0.05
    softness: float = 0.05
    fraction: float = 0.9
    opened: float = 3.0
    seed: int = 0


@dataclass
class ApertureFit:
    """The fitted apertures (element name -> its YAML ``aperture`` mapping; ``detector`` -> width and
    height, mm), the drawing's, and the fit's final objective and wall time (s)."""

    apertures: dict[str, dict]
    drawing: dict[str, dict]
    objective: float
    seconds: float
    shapes: dict[str, str] = field(default_factory=dict)


def _raw(beamline: Beamline) -> dict:
    return beamline.spec.model_dump(mode="json", exclude_none=True, warnings=False)


def fitted_elements(beamline: Beamline) -> list[str]:
    """The mirrors whose aperture is fitted: every one with an aperture that no DOF adjusts (a slit whose
    gap is a DOF keeps it)."""
    spec = beamline.spec.elements
    adjusted = {
        spec[d.element_index].name
        for d in beamline.dofs
        if d.is_shape and spec[d.element_index].shape_target(d.field) == "aperture"
    }
    return [e.name for e in spec if e.aperture is not None and e.name not in adjusted]


def drawing_apertures(beamline: Beamline, shapes: dict[str, str] | None = None) -> dict[str, dict]:
    """Each fitted element's aperture as its file gives it (mm), turned into ``shapes[name]`` where named,
    and the detector's width and height. A bad name or shape is a :class:`UsageError` naming it."""
    shapes = dict(shapes or {})
    names = fitted_elements(beamline)
    for name, shape in shapes.items():
        if name not in names:
            have = ", ".join(names)
            raise UsageError(f"--shape {name}={shape}: no element {name!r} with a fitted aperture (have: {have})")
        if shape not in SHAPES:
            raise UsageError(f"--shape {name}={shape}: the shape must be one of {', '.join(SHAPES)}")
    raw = _raw(beamline)
    out: dict[str, dict] = {}
    for e in raw["elements"]:
        if e["name"] not in names:
            continue
        a = dict(e["aperture"])
        centre = [float(c) for c in a.get("center", (0.0, 0.0))]
        want = shapes.get(e["name"], "circle" if "diameter" in a else "rectangle")
        if want == "circle":
            diameter = float(a["diameter"]) if "diameter" in a else max(float(a["width"]), float(a["height"]))
            out[e["name"]] = {"diameter": diameter, "center": centre}
        else:
            side = float(a["diameter"]) if "diameter" in a else None
            width = side if side is not None else float(a["width"])
            height = side if side is not None else float(a["height"])
            out[e["name"]] = {"width": width, "height": height, "center": centre}
    out["detector"] = {"width": float(raw["detector"]["width"]), "height": float(raw["detector"]["height"])}
    return out


def opened_up(beamline: Beamline, factor: float) -> Beamline:
    """The same beamline with every fitted aperture and the sensor ``factor`` times larger (same centres)."""
    raw = _raw(beamline)
    names = set(fitted_elements(beamline))
    for e in raw["elements"]:
        if e["name"] in names:
            for key in ("diameter", "width", "height"):
                if key in e["aperture"]:
                    e["aperture"][key] = factor * float(e["aperture"][key])
    raw["detector"]["width"] = factor * float(raw["detector"]["width"])
    raw["detector"]["height"] = factor * float(raw["detector"]["height"])
    return Beamline(parse_beamline(raw, beamline.path), beamline.path)


def footprints(
    beamline: Beamline, dofs: np.ndarray, rays: np.ndarray | None = None, opened: float = 3.0, chunk: int = 128
) -> torch.Tensor:
    """Every ray's hit point (local x, y, mm) on each fitted element and on the sensor (u, v), traced with
    the apertures ``opened`` up: (n, E + 1, 2, R) float32, in :func:`fitted_elements` order then the
    sensor. ``rays``: indices of the beamline's rays to keep (all if None). A ray that misses an element
    (or anything before it) "hits" it :data:`FAR` away."""
    wide = opened_up(beamline, opened)
    names = [e.name for e in wide.spec.elements]
    keep = [names.index(n) for n in fitted_elements(beamline)]
    pieces = []
    for start in range(0, len(dofs), chunk):
        d = torch.as_tensor(np.asarray(dofs[start : start + chunk], float))
        with torch.no_grad():
            result = wide.trace(d, paths=True)
            mirror_poses, _ = wide.poses(d, batch=len(d))
            points = result.paths  # (B, R, K + 2, 3): the source, each element, the sensor
            assert points is not None
            stopped = result.lost_at.clone()
            stopped[result.lost_at < 0] = len(names) + 1  # never stopped
            local = []
            for k in keep:
                rotation, origin = pose_to_frame(mirror_poses[:, k])
                xy = to_local(points[:, :, k + 1].transpose(1, 2), rotation, origin)[:, :2]
                local.append(torch.where((stopped > k)[:, None], xy, torch.full_like(xy, FAR)))
            uv = torch.stack([result.u, result.v], 1)
            local.append(torch.where(result.arrived[:, None], uv, torch.full_like(uv, FAR)))
        hits = torch.stack(local, 1)
        pieces.append((hits if rays is None else hits[..., rays]).float())
    return torch.cat(pieces)


class ApertureModel(torch.nn.Module):
    """The apertures as dimensionless parameters (0 = the starting apertures): a centre shift per mirror
    (in ``PriorWidths.translation`` mm) and a log size (in ``PriorWidths.relative``) per mirror axis and
    for the sensor's width and height."""

    def __init__(self, start: dict[str, dict], widths: PriorWidths):
        super().__init__()
        self.names = [n for n in start if n != "detector"]
        self.circle = [("diameter" in start[n]) for n in self.names]
        half = [
            [0.5 * start[n]["diameter"]] * 2 if c else [0.5 * start[n]["width"], 0.5 * start[n]["height"]]
            for n, c in zip(self.names, self.circle, strict=True)
        ]
        half.append([0.5 * start["detector"]["width"], 0.5 * start["detector"]["height"]])
        self.half0 = torch.tensor(half, dtype=torch.float32)
        self.centre0 = torch.tensor([start[n]["center"] for n in self.names] + [[0.0, 0.0]], dtype=torch.float32)
        self.widths = widths
        self.shift = torch.nn.Parameter(torch.zeros(len(self.names), 2))
        self.log_size = torch.nn.Parameter(torch.zeros(len(self.names) + 1, 2))

    def centres(self) -> torch.Tensor:
        shift = torch.cat([self.shift, torch.zeros(1, 2)]) * self.widths.translation
        return self.centre0 + shift

    def halves(self) -> torch.Tensor:
        log_size = self.log_size * self.widths.relative
        circle = torch.tensor(self.circle + [False])[:, None]
        log_size = torch.where(circle, log_size.mean(1, keepdim=True), log_size)  # a circle has one size
        return self.half0 * torch.exp(log_size)

    def outside(self, hits: torch.Tensor) -> torch.Tensor:
        """Signed distance (mm) of every hit outside its element's edge, (n, E + 1, R): > 0 outside."""
        rel = hits - self.centres()[None, :, :, None]
        halves = self.halves()
        out = []
        for k in range(len(self.names) + 1):
            x, y = rel[:, k, 0], rel[:, k, 1]
            if k < len(self.names) and self.circle[k]:
                out.append(torch.sqrt(x * x + y * y + 1e-12) - halves[k, 0])
            else:
                out.append(torch.maximum(x.abs() - halves[k, 0], y.abs() - halves[k, 1]))
        return torch.stack(out, 1)

    def soft_fraction(self, hits: torch.Tensor, softness: float) -> torch.Tensor:
        """The beam's soft arrived fraction (n,): mean over rays of the product of edge sigmoids."""
        return torch.sigmoid(-self.outside(hits) / softness).prod(1).mean(-1)

    def penalty(self) -> torch.Tensor:
        return 0.5 * (self.shift.square().sum() + self.log_size.square().sum())

    def apertures(self) -> dict[str, dict]:
        """The fitted apertures as YAML mappings (mm), rounded to 1 um."""
        centres, halves = self.centres().detach().double(), self.halves().detach().double()
        out: dict[str, dict] = {}
        for k, (name, circle) in enumerate(zip(self.names, self.circle, strict=True)):
            centre = [round(float(c), 4) for c in centres[k]]
            if circle:
                out[name] = {"diameter": round(float(2 * halves[k, 0]), 4), "center": centre}
            else:
                size = {"width": round(float(2 * halves[k, 0]), 4), "height": round(float(2 * halves[k, 1]), 4)}
                out[name] = {**size, "center": centre}
        out["detector"] = {"width": round(float(2 * halves[-1, 0]), 4), "height": round(float(2 * halves[-1, 1]), 4)}
        return out


def fit_apertures(
    beamline: Beamline,
    data: Dataset,
    fitted: np.ndarray,
    shapes: dict[str, str] | None = None,
    settings: ApertureSettings | None = None,
    widths: PriorWidths | None = None,
    progress=None,
) -> ApertureFit:
    """Fit the apertures to where the ``fitted`` rows of ``data`` lost the beam (see the module's text);
    ``progress(step, objective)`` is called after every optimiser step."""
    settings = settings or ApertureSettings()
    widths = widths or PriorWidths()
    start = drawing_apertures(beamline, shapes)
    lost = torch.as_tensor(~np.asarray(data.valid, bool)[fitted])
    if not lost.any() or lost.all():
        raise UsageError(f"{data.path}: the fitted rows need both lost samples and spots to fit apertures on")
    n_rays = beamline.n_rays
    rays = (
        None if settings.rays >= n_rays else np.random.default_rng(settings.seed).choice(n_rays, settings.rays, False)
    )
    began = time.perf_counter()
    hits = footprints(beamline, data.dofs[fitted], rays, settings.opened)
    model = ApertureModel(start, widths)
    optimiser = torch.optim.Adam(model.parameters(), lr=settings.lr)
    y = lost.float()
    weight = torch.where(lost, 0.5 / y.mean(), 0.5 / (1.0 - y.mean()))  # each class half the weight
    objective = torch.tensor(float("nan"))
    for step in range(settings.steps):
        optimiser.zero_grad()
        logit = (settings.fraction - model.soft_fraction(hits, settings.softness)) / 0.02
        data_term = (weight * torch.nn.functional.binary_cross_entropy_with_logits(logit, y, reduction="none")).sum()
        objective = (data_term + model.penalty()) / len(y)
        objective.backward()
        optimiser.step()
        if progress is not None:
            progress(step, float(objective.detach()))
    seconds = time.perf_counter() - began
    return ApertureFit(model.apertures(), start, float(objective.detach()), seconds, dict(shapes or {}))


def with_apertures(beamline: Beamline, apertures: dict[str, dict]) -> Beamline:
    """The same beamline with these apertures (and sensor size) in place."""
    return Beamline(parse_beamline(write_apertures(_raw(beamline), apertures), beamline.path), beamline.path)


def write_apertures(raw: dict, apertures: dict[str, dict]) -> dict:
    """``raw`` (a YAML-ready beamline spec) with the elements' apertures and the sensor's size replaced."""
    for e in raw["elements"]:
        if e["name"] in apertures:
            e["aperture"] = {k: v for k, v in apertures[e["name"]].items()}
    if "detector" in apertures:
        raw["detector"].update(apertures["detector"])
    return raw


def write_provenance(raw: dict, fit: ApertureFit, settings: ApertureSettings, command: str = "") -> dict:
    """Record the fit in ``calibration.apertures``: the drawing's apertures, the settings, the command."""
    raw.setdefault("calibration", {})["apertures"] = {
        "drawing": fit.drawing,
        "shapes": fit.shapes,
        "settings": {
            "rays": settings.rays,
            "steps": settings.steps,
            "softness_mm": settings.softness,
            "fraction": settings.fraction,
        },
        "objective": round(fit.objective, 5),
        "seconds": round(fit.seconds, 1),
        "command": command,
        "date": datetime.date.today().isoformat(),
    }
    return raw
