"""The twin with its unknown numbers as one differentiable vector: what calibration fits.

A :class:`CalibrationModel` wraps a :class:`~optics_twin.Beamline` and exposes the physically
meaningful numbers that an as-built beamline gets wrong, grouped (``--fit`` picks groups):

* ``poses``: every element's nominal pose, six numbers each (mm, degrees), fixed elements included;
* ``detector``: the detector's pose (mm, degrees);
* ``surfaces``: each curved mirror's radius or focal length (mm);
* ``source``: its position (mm), direction (two small angles about its transverse axes, degrees)
  and size (waist and divergence of a laser; the cone half-angles of a point source);
* ``motion``: each adjustable element's motion matrix, the columns of the DOFs it adjusts (how far
  each motor moves every pose number: dimensionless, mm/deg or deg/mm);
* ``readout``: the size readout's scale and offset (mm) for each semi-axis: a measurement model, for
  data whose semi-axes are not the traced 2-sigma half-widths.

Every number is written ``value = drawing + sigma * theta`` (``sigma`` its prior width, in its own
unit), or ``drawing * exp(sigma * theta)`` for a positive size, so the optimiser works on ``theta``,
a dimensionless vector that is 0 at the drawing: raw mm and degrees on one optimiser make one crawl
and the other overshoot. ``states(theta, dofs)`` traces through the tracer in torch, so Jacobians
come from autograd. ``to_spec(theta)`` writes the fitted numbers back into an ordinary beamline spec.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass, replace

import numpy as np
import torch

from optics_twin.beamline import Beamline
from optics_twin.ellipse import spot_stats
from optics_twin.errors import BeamlineError
from optics_twin.pose import POSE_FIELDS
from optics_twin.source import GaussianBeam, SynchrotronSource, differentiable_rays, transverse_frame
from optics_twin.tracer import Mirror, trace

GROUPS = ("poses", "detector", "surfaces", "source", "motion", "readout")
"""Parameter groups, in the order they appear in the vector."""

STATE_NAMES = ("cx", "cy", "a", "b")


@dataclass(frozen=True)
class PriorWidths:
    """Expected size of each kind of error (the prior's one sigma): the scale ``theta`` is measured in.

    ``translation`` mm, ``tilt`` degrees, ``relative`` a fraction (radii, focal lengths, source sizes,
    readout scales), ``motion`` the dimensionless entries of a motion matrix (mm per mm, degree per
    degree), ``motion_lever`` mm of translation per degree of tilt, ``motion_wobble`` degrees of tilt
    per mm of translation, ``size_offset`` mm.
    """

    translation: float = 1.0
    tilt: float = 0.2
    relative: float = 0.05
    motion: float = 0.2
    motion_lever: float = 1.0
    motion_wobble: float = 0.02
    size_offset: float = 0.02


@dataclass(frozen=True)
class Parameter:
    """One fitted number: ``name`` (e.g. ``pose.m1.tilt_x``), its group, unit and prior width ``sigma``."""

    name: str
    group: str
    unit: str
    sigma: float
    log: bool = False  # value = drawing * exp(sigma * theta) instead of drawing + sigma * theta


def _pose_sigma(field: str, widths: PriorWidths) -> tuple[float, str]:
    return (widths.tilt, "deg") if field.startswith("tilt") else (widths.translation, "mm")


class CalibrationModel:
    """The beamline's fitted numbers as a vector ``theta`` (0 = the drawing), and the twin as a function of it."""

    def __init__(
        self,
        beamline: Beamline,
        groups: tuple[str, ...] = GROUPS,
        widths: PriorWidths = PriorWidths(),
        n_rays: int | None = None,
        only: tuple[str, ...] | None = None,
    ):
        """``only``: shell-style patterns (``pose.m1.tilt_x``, ``surface.*.q``): of the groups' numbers,
        fit those whose names match one (default: all of them)."""
        unknown = set(groups) - set(GROUPS)
        if unknown:
            raise ValueError(f"unknown parameter groups {sorted(unknown)}; expected some of {', '.join(GROUPS)}")
        for field, unsupported in (
            ("detector 'readout.centre'", beamline.centre != "centroid"),
            ("source 'waist_after'", bool(beamline.spec.source.waist_after)),
        ):
            if unsupported:
                raise BeamlineError(
                    f"{beamline.path}: {field}: calibration traces centroids of a source's own plane only"
                )
        self.beamline, self.groups, self.widths = beamline, tuple(groups), widths
        self.only = tuple(only) if only else None
        self.n_rays = n_rays or beamline.n_rays
        self.parameters: list[Parameter] = []
        self._build()
        if not self.parameters:
            raise ValueError(f"no parameter of the groups {list(groups)} matches {list(only or [])}")
        self._index = {p.name: i for i, p in enumerate(self.parameters)}

    # --- the parameter list ---------------------------------------------------------------------
    def _add(self, group, name, unit, sigma, log=False):
        if group in self.groups and (self.only is None or any(fnmatch.fnmatchcase(name, p) for p in self.only)):
            self.parameters.append(Parameter(name, group, unit, sigma, log))

    def _build(self) -> None:
        bl, w = self.beamline, self.widths
        for mirror in bl.mirrors:
            for field in POSE_FIELDS:
                sigma, unit = _pose_sigma(field, w)
                self._add("poses", f"pose.{mirror.name}.{field}", unit, sigma)
        for field in POSE_FIELDS:
            sigma, unit = _pose_sigma(field, w)
            self._add("detector", f"pose.{bl.detector.name}.{field}", unit, sigma)
        for mirror in bl.mirrors:
            for field in mirror.surface.shape():
                self._add("surfaces", f"surface.{mirror.name}.{field}", "mm", w.relative, log=True)
        for axis in "xyz":
            self._add("source", f"source.position.{axis}", "mm", w.translation)
        for axis in ("e1", "e2"):
            self._add("source", f"source.direction.{axis}", "deg", w.tilt)
        if isinstance(bl.source, GaussianBeam):
            self._add("source", "source.waist", "mm", w.relative * 4, log=True)
            if bl.source.divergence > 0:
                self._add("source", "source.divergence", "deg", w.relative * 4, log=True)
        elif isinstance(bl.source, SynchrotronSource):
            for k, axis in enumerate(("h", "v")):
                if bl.source.size[k] > 0:
                    self._add("source", f"source.size.{axis}", "mm", w.relative * 4, log=True)
                if bl.source.divergence[k] > 0:
                    self._add("source", f"source.divergence.{axis}", "deg", w.relative * 4, log=True)
        else:
            self._add("source", "source.half_angle.1", "deg", w.relative * 4, log=True)
            self._add("source", "source.half_angle.2", "deg", w.relative * 4, log=True)
            if bl.source.core_diameter > 0:
                self._add("source", "source.core_diameter", "mm", w.relative * 4, log=True)
        adjusted: dict[str, list] = {}
        for dof in bl.dofs:
            local_turn = bl.motion_local[dof.element_index] and dof.field.startswith("tilt")
            if not dof.is_shape and not local_turn:  # benders, slit gaps and exact turns have no motion column
                adjusted.setdefault(dof.element, []).append(dof.field)
        for element, fields in adjusted.items():
            for column in fields:
                for row in POSE_FIELDS:
                    row_tilt, column_tilt = row.startswith("tilt"), column.startswith("tilt")
                    if row_tilt == column_tilt:
                        sigma, unit = w.motion, "1"
                    elif column_tilt:
                        sigma, unit = w.motion_lever, "mm/deg"
                    else:
                        sigma, unit = w.motion_wobble, "deg/mm"
                    self._add("motion", f"motion.{element}[{row},{column}]", unit, sigma)
        # the size readout only: a scale of the centre would be a pixel size, which the detector's
        # distance and the mirrors' levers already express (and would hide geometry if fitted here)
        for name in ("a", "b"):
            self._add("readout", f"readout.scale.{name}", "1", w.relative, log=True)
            self._add("readout", f"readout.offset.{name}", "mm", w.size_offset)

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.parameters]

    @property
    def size(self) -> int:
        return len(self.parameters)

    def zeros(self, dtype=torch.float64) -> torch.Tensor:
        return torch.zeros(self.size, dtype=dtype)

    # --- theta -> physical numbers ----------------------------------------------------------------
    def _value(self, theta: torch.Tensor, name: str, drawing) -> torch.Tensor:
        """The physical number ``name`` at ``theta`` (B, P): (B,); the drawing's where it is not fitted."""
        i = self._index.get(name)
        drawing_t = torch.as_tensor(float(drawing), dtype=theta.dtype, device=theta.device)
        if i is None:
            return drawing_t.expand(theta.shape[0])
        p = self.parameters[i]
        if p.log:
            return drawing_t * torch.exp(p.sigma * theta[:, i])
        return drawing_t + p.sigma * theta[:, i]

    def physical(self, theta) -> dict:
        """Every fitted number at ``theta`` (P,) in its unit: ``{name: (drawing, fitted, unit)}``."""
        theta = torch.as_tensor(np.asarray(theta, float))
        with torch.no_grad():
            drawing = self.physical_tensors(torch.zeros_like(theta))["lookup"]
            fitted = self.physical_tensors(theta)["lookup"]
        return {p.name: (float(drawing[p.name][0]), float(fitted[p.name][0]), p.unit) for p in self.parameters}

    def physical_tensors(self, theta: torch.Tensor) -> dict:
        """The beamline's numbers at ``theta`` ((P,) or one row per configuration, (B, P)), each with a
        leading batch dimension (1 or B): mirror poses (B, K, 6), detector pose (B, 6), motion matrices
        (B, K, 6, 6), surfaces ``{mirror: (B,)}``, source fields, readout scale and offset (B, 4), and
        ``lookup``, every parameter's physical value by name."""
        theta = theta.reshape(-1, self.size)
        bl = self.beamline
        lookup: dict[str, torch.Tensor] = {}

        def value(name, drawing):
            lookup[name] = self._value(theta, name, drawing)
            return lookup[name]

        def stack(values, dim=-1):
            return torch.stack(list(values), dim=dim)

        mirror_poses = stack(
            (
                stack(value(f"pose.{m.name}.{f}", bl.nominal_poses[k, j]) for j, f in enumerate(POSE_FIELDS))
                for k, m in enumerate(bl.mirrors)
            ),
            dim=1,
        )
        detector_pose = stack(
            value(f"pose.{bl.detector.name}.{f}", bl.detector_pose[j]) for j, f in enumerate(POSE_FIELDS)
        )
        motion = stack(
            (
                stack(
                    (
                        stack(
                            value(f"motion.{m.name}[{row},{col}]", bl.motion[k][r, c])
                            for c, col in enumerate(POSE_FIELDS)
                        )
                        for r, row in enumerate(POSE_FIELDS)
                    ),
                    dim=1,
                )
                for k, m in enumerate(bl.mirrors)
            ),
            dim=1,
        )
        surfaces = {
            m.name: {field: value(f"surface.{m.name}.{field}", v) for field, v in m.surface.shape().items()}
            for m in bl.mirrors
            if m.surface.shape_fields
        }
        src = bl.source
        frame = torch.as_tensor(transverse_frame(src.direction), dtype=theta.dtype)
        position = stack(value(f"source.position.{a}", src.position[i]) for i, a in enumerate("xyz"))
        e1 = torch.deg2rad(value("source.direction.e1", 0.0))[:, None]
        e2 = torch.deg2rad(value("source.direction.e2", 0.0))[:, None]
        direction = frame[2] + torch.tan(e1) * frame[0] + torch.tan(e2) * frame[1]
        source = {"position": position, "direction": direction}
        if isinstance(src, GaussianBeam):
            source["waist"] = value("source.waist", src.waist)
            source["divergence"] = value("source.divergence", src.divergence)
        elif isinstance(src, SynchrotronSource):
            source["size"] = stack(value(f"source.size.{a}", src.size[k]) for k, a in enumerate(("h", "v")))
            source["divergence"] = stack(
                value(f"source.divergence.{a}", src.divergence[k]) for k, a in enumerate(("h", "v"))
            )
        else:
            halves = np.broadcast_to(src.half_angle, 2).astype(float)
            source["half_angle"] = stack(value(f"source.half_angle.{i + 1}", halves[i]) for i in range(2))
            source["core_diameter"] = value("source.core_diameter", src.core_diameter)
        scale = stack(value(f"readout.scale.{n}", bl.readout_scale[i]) for i, n in enumerate(STATE_NAMES))
        offset = stack(value(f"readout.offset.{n}", bl.readout_offset[i]) for i, n in enumerate(STATE_NAMES))
        return {
            "mirror_poses": mirror_poses,
            "detector_pose": detector_pose,
            "motion": motion,
            "surfaces": surfaces,
            "source": source,
            "readout": (scale, offset),
            "lookup": lookup,
        }

    # --- the twin at theta ------------------------------------------------------------------------
    def states(self, theta: torch.Tensor, dofs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Reported states (n, 4) mm and valid (n,) for DOF offsets ``dofs`` (n, D) (mm, degrees) at ``theta``.

        ``theta`` is (P,), or (n, P) with one row per configuration: then row i of the states depends
        on row i of theta only, so one backward pass per state component gives the whole Jacobian
        (see :func:`jacobian`). Differentiable in ``theta`` and ``dofs``; float64.
        """
        return self.states_on_sensors(theta, dofs, [None])[0]

    def states_on_sensors(self, theta: torch.Tensor, dofs: torch.Tensor, sensors) -> list:
        """:meth:`states` as several cameras read it, for one trace: ``sensors`` as in
        :meth:`optics_twin.Beamline.state_on_sensors` ((width, height) mm within the file's detector, or None)."""
        bl = self.beamline
        parts = self.physical_tensors(theta)
        n = dofs.shape[0]
        # pose offsets from the motors: DOF j moves its element along column j of its motion matrix
        pose_dofs = [j for j, d in enumerate(bl.dofs) if not d.is_shape]
        columns = (
            torch.stack(
                [
                    parts["motion"][:, bl.dofs[j].element_index, :, POSE_FIELDS.index(bl.dofs[j].field)]
                    for j in pose_dofs
                ],
                dim=1,
            )
            if pose_dofs
            else parts["motion"].new_zeros(parts["motion"].shape[0], 0, 6)
        )  # (B, D_pose, 6)
        owner = torch.zeros(len(pose_dofs), len(bl.mirrors), dtype=theta.dtype)
        owner[torch.arange(len(pose_dofs)), [bl.dofs[j].element_index for j in pose_dofs]] = 1.0
        mirror_poses = parts["mirror_poses"] + torch.einsum("bj,bjf,jk->bkf", dofs[:, pose_dofs], columns, owner)
        if bl._local_turns:  # motors that turn an element about its own axes: exact compositions
            padded = torch.cat([mirror_poses, mirror_poses.new_zeros(mirror_poses.shape[0], 1, 6)], dim=1)
            mirror_poses = bl.turn_locally(padded.expand(n, -1, -1), dofs)[:, :-1]
        detector_pose = parts["detector_pose"].expand(n, 6)
        per_config = theta.ndim == 2
        mirrors = [
            self._mirror(m, {f: v if per_config else v[0] for f, v in parts["surfaces"][m.name].items()})
            if m.name in parts["surfaces"]
            else m
            for m in bl.mirrors
        ]
        mirrors = bl.mirrors_at(dofs, mirrors)  # benders and slit gaps, on top of the fitted shapes
        source = parts["source"] if per_config else {k: v[0] for k, v in parts["source"].items()}
        origins, directions = differentiable_rays(bl.source, self.n_rays, dtype=theta.dtype, **source)
        result = trace(mirrors, bl.detector, origins, directions, mirror_poses, detector_pose)
        scale, offset = parts["readout"]
        answers = []
        for sensor in sensors:
            stats = spot_stats(result.u, result.v, bl.arrived_on(result, sensor), bl.min_arrived(self.n_rays))
            reported = stats.state * scale + offset
            if bl.readout_slopes.any():  # the file's empirical size correction, held fixed (not fitted here)
                reported = reported + dofs @ torch.as_tensor(bl.readout_slopes, dtype=dofs.dtype).T
            answers.append((torch.where(stats.valid[:, None], reported, 0.0), stats.valid))
        return answers

    @staticmethod
    def _mirror(mirror: Mirror, values: dict) -> Mirror:
        return replace(mirror, surface=mirror.surface.with_shape(**values))

    # --- theta -> a beamline file ---------------------------------------------------------------------
    def to_spec_dict(self, theta) -> dict:
        """The beamline's spec (as plain YAML-ready data) with the numbers at ``theta`` written in."""
        theta = torch.as_tensor(np.asarray(theta, float))
        with torch.no_grad():
            parts = self.physical_tensors(theta)
        parts = {
            "mirror_poses": parts["mirror_poses"][0],
            "detector_pose": parts["detector_pose"][0],
            "motion": parts["motion"][0],
            "surfaces": {k: {f: v[0] for f, v in fields.items()} for k, fields in parts["surfaces"].items()},
            "source": {k: v[0] for k, v in parts["source"].items()},
            "readout": tuple(v[0] for v in parts["readout"]),
        }
        bl = self.beamline
        raw = bl.spec.model_dump(mode="json", exclude_none=True, warnings=False)
        for k, element in enumerate(raw["elements"]):
            element["pose"] = {f: float(parts["mirror_poses"][k, j]) for j, f in enumerate(POSE_FIELDS)}
            for placed in ("along_beam", "grazing", "square_to_beam"):  # the poses written are global, tilts too
                element.pop(placed, None)
            name = element["name"]
            for field, value in parts["surfaces"].get(name, {}).items():
                element[field] = float(value)
            if element.get("adjust") and element.get("motion") != "local":  # local motion is the mirror's own axes
                matrix = parts["motion"][k].numpy()
                if not np.array_equal(matrix, np.eye(6)):
                    element["motion"] = {"matrix": [[float(v) for v in row] for row in matrix]}
        raw["detector"]["pose"] = {f: float(parts["detector_pose"][j]) for j, f in enumerate(POSE_FIELDS)}
        raw["detector"].pop("along_beam", None)
        raw["detector"].pop("square_to_beam", None)
        source = parts["source"]
        raw["source"]["position"] = [float(v) for v in source["position"]]
        direction = source["direction"] / torch.linalg.norm(source["direction"])
        raw["source"]["direction"] = [float(v) for v in direction]
        if "waist" in source:
            raw["source"]["waist"] = float(source["waist"])
            raw["source"]["divergence"] = float(source["divergence"])
        elif "size" in source:
            raw["source"]["size"] = [float(v) for v in source["size"]]
            raw["source"]["divergence"] = [float(v) for v in source["divergence"]]
        else:
            raw["source"]["half_angle"] = [float(v) for v in source["half_angle"]]
            raw["source"]["core_diameter"] = float(source["core_diameter"])
        scale, offset = parts["readout"]
        if not (np.allclose(scale.numpy(), 1.0, rtol=0, atol=0) and np.all(offset.numpy() == 0)):
            slopes = raw["detector"].get("readout", {}).get("dof_slopes")
            raw["detector"]["readout"] = {"scale": [float(v) for v in scale], "offset": [float(v) for v in offset]}
            if slopes:
                raw["detector"]["readout"]["dof_slopes"] = slopes
        return raw


def jacobian(model: CalibrationModel, theta: torch.Tensor, dofs: torch.Tensor, chunk: int = 512):
    """States (n, 4), valid (n,) and the Jacobian d state / d theta (n, 4, P) at ``theta`` (P,), by autograd.

    Each configuration gets its own copy of theta, so four backward passes (one per state
    component) give every row's gradient at once, in chunks of ``chunk`` configurations.
    """
    states, valid, jac = [], [], []
    for start in range(0, dofs.shape[0], chunk):
        x = dofs[start : start + chunk]
        rows = theta.detach().expand(x.shape[0], -1).clone().requires_grad_(True)
        s, v = model.states(rows, x)
        grads = [torch.autograd.grad(s[:, c].sum(), rows, retain_graph=c < 3)[0] for c in range(4)]
        states.append(s.detach())
        valid.append(v)
        jac.append(torch.stack(grads, dim=1))
    return torch.cat(states), torch.cat(valid), torch.cat(jac)
