"""A beamline built from its YAML file: the source, the mirrors, the detector and the adjustable DOFs.

:func:`load` reads and validates a file and returns a :class:`Beamline`. Its DOFs are the adjustable
pose numbers the YAML declares, named ``"<element>.<field>"`` (for example ``"m1.tilt_x"``), in file
order; a DOF vector holds offsets from the nominal pose in the YAML's units (mm for x, y, z and
degrees for tilts). :meth:`Beamline.state` is the twin's whole answer: a batch of DOF vectors in,
spot states ``[cx, cy, a, b]`` (mm) and a beam-arrived mask out.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from optics_twin.apertures import CircularAperture, RectangularAperture
from optics_twin.ellipse import SpotStats, centred_on, spot_stats
from optics_twin.pose import (
    POSE_FIELDS,
    grazing_frame,
    local_motion_matrix,
    square_frame,
    tilts_from_rotation,
    turned_tilts,
)
from optics_twin.schema import (
    BeamlineError,
    BeamlineSpec,
    CircularApertureSpec,
    MotionSpec,
    ReadoutSpec,
    read_beamline,
)
from optics_twin.slope_errors import HeightMapped, build_profile
from optics_twin.source import move_to_source_plane, source_from_spec
from optics_twin.surfaces import SURFACE_TYPES, Surface
from optics_twin.tracer import DetectorPlane, Mirror, TraceResult, trace

_MAX_RAYS_PER_CHUNK = 2**21  # configurations x rays traced in one call; bounds memory to ~1 GB


@dataclass(frozen=True)
class Dof:
    """One adjustable degree of freedom: ``field`` of element ``element`` may move within [low, high].

    ``low``, ``high`` and ``step`` (the largest move of one agent action) are offsets from nominal in
    ``unit`` ("mm" for x, y, z and for shape DOFs; "deg" for tilts). A *shape* DOF moves a number of the
    element's shape rather than its pose: a bender's radius (``m1.R``), an ellipse's image distance
    (``m1.q``), a slit's gap (``s1.width``).
    """

    name: str
    element: str
    element_index: int
    field: str
    low: float
    high: float
    step: float
    nominal: float = 0.0  # the value at offset 0 (mm or degrees): the file's pose or shape number

    @property
    def unit(self) -> str:
        return "deg" if self.field.startswith("tilt") else "mm"

    @property
    def is_shape(self) -> bool:
        return self.field not in POSE_FIELDS


@dataclass
class Scene:
    """Everything a picture of one configuration needs, from one trace: the spot (with every ray's path and
    fate) and the world poses (mm, degrees) the elements were traced at."""

    spot: Spot
    mirror_poses: np.ndarray  # (K, 6)
    detector_pose: np.ndarray  # (6,)


@dataclass
class Spot:
    """The detector's reading for a batch: spot statistics, ray counts and where rays were lost."""

    stats: SpotStats
    launched: int
    lost: dict[str, torch.Tensor]  # element or detector name -> (B,) rays lost there
    result: TraceResult


class Beamline:
    """A traceable beamline. Build it with :func:`load`; see the module docstring for conventions."""

    def __init__(self, spec: BeamlineSpec, path: str = "<beamline>", file_bytes: bytes = b""):
        self.spec = spec
        self.path = path
        self.name = spec.name
        self._profiles: list[str] = []  # digests of the elements' height profiles, for the physics hash
        self.file_sha256 = hashlib.sha256(file_bytes).hexdigest()
        self.source = source_from_spec(spec.source)
        self.mirrors = [
            Mirror(
                name=e.name,
                surface=self._surface(k, e),
                aperture=(
                    CircularAperture(e.aperture.diameter, e.aperture.center)
                    if isinstance(e.aperture, CircularApertureSpec)
                    else RectangularAperture(e.aperture.width, e.aperture.height, e.aperture.center)
                ),
                facing=1.0 if e.facing == "+z" else -1.0,
            )
            for k, e in enumerate(spec.elements)
        ]
        self.detector = DetectorPlane(
            spec.detector.name,
            spec.detector.width,
            spec.detector.height,
            facing={None: 0.0, "+z": 1.0, "-z": -1.0}[spec.detector.facing],
        )
        self.nominal_poses = np.array([e.pose.as_tuple() for e in spec.elements], dtype=float)
        self.detector_pose = np.array(spec.detector.pose.as_tuple(), dtype=float)
        self.motion_local = [False] * len(self.mirrors)
        self._place_by_beam()
        self.sha256 = physics_hash(spec, self._profiles)
        self.n_rays = spec.rays
        self.dofs: list[Dof] = []
        for k, e in enumerate(spec.elements):
            for field in (*POSE_FIELDS, *type(e).shape_dofs):  # canonical order, whatever the YAML's order
                if e.adjust and field in e.adjust:
                    r = e.adjust[field]
                    step = r.step if r.step is not None else (r.range[1] - r.range[0]) / 2.0
                    nominal = (
                        e.shape_value(field)
                        if field not in POSE_FIELDS
                        else self.nominal_poses[k, POSE_FIELDS.index(field)]
                    )
                    self.dofs.append(
                        Dof(f"{e.name}.{field}", e.name, k, field, r.range[0], r.range[1], step, float(nominal))
                    )
        # the motion model: DOF j moves the pose numbers of its element along column j of the
        # element's motion matrix (the identity unless the file says otherwise)
        self.motion = np.array(
            [
                local_motion_matrix(self.nominal_poses[k, 3:])
                if self.motion_local[k]
                else np.array((e.motion if isinstance(e.motion, MotionSpec) else MotionSpec.identity()).matrix, float)
                for k, e in enumerate(spec.elements)
            ]
        )
        self._selection = np.zeros((len(self.dofs), len(self.mirrors) + 1, 6))
        for j, dof in enumerate(self.dofs):
            if not dof.is_shape:
                self._selection[j, dof.element_index, :] = self.motion[dof.element_index][
                    :, POSE_FIELDS.index(dof.field)
                ]
        # elements whose motors turn them about their own axes: (k, DOF index for tilt_x, tilt_y, tilt_z or None)
        self._local_turns = []
        for k, local in enumerate(self.motion_local):
            columns = [
                self.dof_names.index(f"{self.mirrors[k].name}.{f}")
                if f"{self.mirrors[k].name}.{f}" in self.dof_names
                else None
                for f in ("tilt_x", "tilt_y", "tilt_z")
            ]
            if local and any(c is not None for c in columns):
                self._local_turns.append((k, columns))
        self._shape_dofs = [
            (j, d.element_index, d.field, spec.elements[d.element_index].shape_target(d.field))
            for j, d in enumerate(self.dofs)
            if d.is_shape
        ]
        readout = spec.detector.readout or ReadoutSpec()
        self.centre = readout.centre or "centroid"
        self.readout_scale = np.array(readout.scale, dtype=float)
        self.readout_offset = np.array(readout.offset, dtype=float)
        self.readout_slopes = np.zeros((4, len(self.dofs)))  # (4, D): mm of reported state per DOF unit
        names = [d.name for d in self.dofs]
        for name, slopes in (readout.dof_slopes or {}).items():
            if name not in names:
                raise BeamlineError(
                    f"{path}: detector {spec.detector.name!r}, field 'readout.dof_slopes': {name!r} is not a DOF "
                    f"of this beamline (its DOFs: {', '.join(names) or 'none'})"
                )
            self.readout_slopes[:, names.index(name)] = slopes
        self._ray_cache: dict[tuple, tuple[torch.Tensor, torch.Tensor]] = {}

    def _surface(self, k: int, element) -> Surface:
        """Element ``k``'s surface from its spec, with its height error (``slope_error``) if it has one."""
        surface = SURFACE_TYPES[element.type].from_spec(element)
        if element.slope_error is None:
            return surface
        where = f"{self.path}: element {element.name!r} (elements[{k}])"
        profile = build_profile(element.slope_error, element.aperture, Path(self.path).parent, where)
        self._profiles.append(profile.digest)
        return HeightMapped(surface, profile)

    def _chief_ray(self, upto: int) -> tuple[np.ndarray, np.ndarray, int]:
        """The source's chief ray after the first ``upto`` mirrors at their nominal poses (so far):
        its point (mm) and unit direction, global, and the index of the mirror that lost it (-1: none)."""
        position = np.array(self.spec.source.position, dtype=float)
        direction = np.array(self.spec.source.direction, dtype=float)
        direction /= np.linalg.norm(direction)
        if upto == 0:
            return position, direction, -1
        origins = torch.as_tensor(position, dtype=torch.float64)[:, None]
        directions = torch.as_tensor(direction, dtype=torch.float64)[:, None]
        poses = torch.as_tensor(self.nominal_poses[None, :upto], dtype=torch.float64)
        result = trace(
            self.mirrors[:upto], self.detector, origins, directions, poses, torch.zeros(1, 6, dtype=torch.float64)
        )
        lost = int(result.lost_at[0, 0])
        assert result.leaving is not None  # the tracer always records where rays leave
        point, leaving = result.leaving
        return point[0, :, 0].numpy(), leaving[0, :, 0].numpy(), lost if 0 <= lost < upto else -1

    def _place_by_beam(self) -> None:
        """Place and orient elements from the source's chief ray, in beam order, tracing it once.

        ``along_beam``: the element's origin goes that far along the chief ray leaving the element before
        it (its pose's x, y, z add to that point). ``grazing``: its tilts make the arriving chief ray meet
        it at that angle and leave towards the given side. ``square_to_beam``: its tilts put it square to
        the arriving ray. ``motion: local``: its motors move it along and about its own axes. One
        single-element trace per element: linear in their number."""
        specs: list[Any] = [*self.spec.elements, self.spec.detector]
        names = self.element_names
        point = np.array(self.spec.source.position, dtype=float)
        direction = np.array(self.spec.source.direction, dtype=float)
        direction /= np.linalg.norm(direction)
        lost = -1
        for k, element in enumerate(specs):
            where = "detector" if k == len(self.mirrors) else f"element {element.name!r}"
            pose = self.detector_pose if k == len(self.mirrors) else self.nominal_poses[k]
            orient = getattr(element, "grazing", None), element.square_to_beam
            for field, given in (
                ("along_beam", element.along_beam),
                ("grazing", orient[0]),
                ("square_to_beam", orient[1]),
            ):
                if given is not None and lost >= 0:
                    raise BeamlineError(
                        f"{self.path}: {where}, field '{field}': the source's chief ray is lost at "
                        f"{names[lost]!r} before it, so there is no beam to place it by"
                    )
            if element.along_beam is not None:
                pose[:3] += point + element.along_beam * direction
            try:
                if orient[0] is not None:
                    pose[3:] = tilts_from_rotation(grazing_frame(direction, orient[0].towards, orient[0].angle))
                elif orient[1] is not None:
                    pose[3:] = tilts_from_rotation(square_frame(direction, orient[1].up))
            except ValueError as error:
                field = "grazing.towards" if orient[0] is not None else "square_to_beam.up"
                raise BeamlineError(f"{self.path}: {where}, field '{field}': {error}") from None
            if k < len(self.mirrors) and getattr(element, "motion", None) == "local":
                self.motion_local[k] = True
            if k < len(self.mirrors) and lost < 0:
                point, direction, missed = self._through(k, point, direction)
                lost = k if missed else -1

    def _through(self, k: int, point: np.ndarray, direction: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """The chief ray (point and direction, global, mm) after element ``k`` at its nominal pose, and
        whether the element lost it."""
        result = trace(
            [self.mirrors[k]],
            self.detector,
            torch.as_tensor(point, dtype=torch.float64)[:, None],
            torch.as_tensor(direction, dtype=torch.float64)[:, None],
            torch.as_tensor(self.nominal_poses[None, k : k + 1], dtype=torch.float64),
            torch.zeros(1, 6, dtype=torch.float64),
        )
        assert result.leaving is not None
        leaving_point, leaving = result.leaving
        return leaving_point[0, :, 0].numpy(), leaving[0, :, 0].numpy(), int(result.lost_at[0, 0]) == 0

    def beam_directions(self) -> np.ndarray:
        """The chief ray's direction arriving at each mirror and at the detector (K + 1, 3), global,
        at the nominal poses; NaN rows where the chief ray was lost before reaching that element."""
        k_all = len(self.mirrors)
        source, first, _ = self._chief_ray(0)
        out = np.full((k_all + 1, 3), np.nan)
        out[0] = first
        if k_all == 0:
            return out
        origins = torch.as_tensor(source, dtype=torch.float64)[:, None]
        poses = torch.as_tensor(self.nominal_poses[None], dtype=torch.float64)
        result = trace(
            self.mirrors,
            self.detector,
            origins,
            torch.as_tensor(first, dtype=torch.float64)[:, None],
            poses,
            torch.as_tensor(self.detector_pose[None], dtype=torch.float64),
            record_paths=True,
        )
        lost = int(result.lost_at[0, 0])
        reached = k_all if not 0 <= lost < k_all else lost  # mirrors 0 .. reached-1 reflected it
        assert result.paths is not None and result.leaving is not None  # record_paths=True
        points = result.paths[0, 0].numpy()  # source, each mirror's hit, the detector's
        for k in range(1, reached):
            step = points[k + 1] - points[k]
            out[k] = step / np.linalg.norm(step)
        if reached == k_all:
            out[k_all] = result.leaving[1][0, :, 0].numpy()
        elif reached > 0:  # lost at mirror `reached`: it arrived there, but its path has no point on it
            out[reached] = self._chief_ray(reached)[1]
        return out

    # --- description -----------------------------------------------------------------------------
    @property
    def dof_names(self) -> list[str]:
        """Adjustable DOF names, ``"<element>.<field>"``, in the order of every DOF vector."""
        return [d.name for d in self.dofs]

    @property
    def dof_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Low and high offsets from nominal, (D,) each, in mm or degrees (see :attr:`Dof.unit`)."""
        return np.array([d.low for d in self.dofs]), np.array([d.high for d in self.dofs])

    @property
    def dof_steps(self) -> np.ndarray:
        """Largest move per agent action for each DOF, (D,), mm or degrees."""
        return np.array([d.step for d in self.dofs])

    @property
    def element_names(self) -> list[str]:
        """Mirror names in beam order, then the detector's: the keys of :attr:`Spot.lost`."""
        return [m.name for m in self.mirrors] + [self.detector.name]

    def with_wider_camera(self, factor: float) -> Beamline:
        """The same beamline with a camera ``factor`` (>= 1) times as wide and as high: a sensor that
        sees further, nothing else changed (its pixel grid is dropped: states come from the rays, and
        images are the real camera's). For training, where exploration that carries the spot past the
        real sensor's edge need not end an episode, and for models whose predictions must exist there."""
        if not factor >= 1.0:
            raise BeamlineError(f"{self.path}: a wider camera needs a factor >= 1, got {factor!r}")
        detector = self.spec.detector
        wider = detector.model_copy(
            update={"width": detector.width * factor, "height": detector.height * factor, "pixels": None}
        )
        return Beamline(self.spec.model_copy(update={"detector": wider}), f"{self.path} (camera x{factor:g})")

    def min_arrived(self, n_rays: int) -> int:
        """Fewest rays on the sensor that still count as a spot (the detector's min_arrived_fraction)."""
        return max(3, math.ceil(self.spec.detector.min_arrived_fraction * n_rays))

    def offsets_from_settings(self, settings: dict[str, float]) -> np.ndarray:
        """Pose offsets ``(K + 1, 6)`` for ``{"<element>.<field>": value}`` (mm or degrees), any element.

        Unlike DOF vectors this reaches every pose number of every element and of the detector,
        adjustable or not, for exploring a beamline by hand. The field ``along`` (mm) moves an element
        along the chief ray arriving at it (nominal geometry): ``detector.along=2`` is a focus scan.
        """
        offsets = np.zeros((len(self.mirrors) + 1, 6))
        names = self.element_names
        directions = None
        for key, value in settings.items():
            element, _, field = key.rpartition(".")
            if element not in names:
                raise BeamlineError(
                    f"{self.path}: unknown element {element!r} in {key!r}; elements: {', '.join(names)}"
                )
            if field not in (*POSE_FIELDS, "along"):
                raise BeamlineError(
                    f"{self.path}: element {element!r}, unknown field {field!r} in {key!r}; "
                    f"movable fields: {', '.join(POSE_FIELDS)}, along"
                )
            if not math.isfinite(value):
                raise BeamlineError(f"{self.path}: element {element!r}, field {field!r}: value must be finite")
            k = names.index(element)
            if field == "along":
                directions = self.beam_directions() if directions is None else directions
                if np.isnan(directions[k]).any():
                    raise BeamlineError(
                        f"{self.path}: element {element!r}, field 'along': the chief ray does not reach it"
                    )
                offsets[k, :3] += value * directions[k]
            else:
                offsets[k, POSE_FIELDS.index(field)] += value
        return offsets

    # --- tracing ----------------------------------------------------------------------------------
    def rays(self, n_rays: int | None = None, seed: int | None = None, dtype=torch.float64, device=None):
        """Source rays as ``(3, N)`` origins (mm) and unit directions; deterministic unless ``seed``."""
        n_rays = n_rays or self.n_rays
        device = torch.device(device or "cpu")
        key = (n_rays, seed, dtype, device)
        if key not in self._ray_cache:
            o, d = self.source.rays(n_rays, seed)
            if self.spec.source.waist_after:
                o = move_to_source_plane(o, d, self.spec.source.direction, self.spec.source.waist_after)
            self._ray_cache[key] = (
                torch.as_tensor(o.T.copy(), dtype=dtype, device=device),
                torch.as_tensor(d.T.copy(), dtype=dtype, device=device),
            )
        return self._ray_cache[key]

    def poses(self, dofs=None, offsets=None, batch: int = 1, dtype=torch.float64, device=None):
        """Mirror poses (B, K, 6) and detector poses (B, 6), mm and degrees.

        ``dofs``: (B, D) adjustable-DOF offsets (torch keeps gradients); ``offsets``: (K + 1, 6) or
        (B, K + 1, 6) extra offsets for any pose number (see :meth:`offsets_from_settings`).
        """
        nominal, selection = self.pose_tensors(dtype, device)
        poses = nominal.expand(batch, -1, -1)
        if dofs is not None:
            poses = poses + torch.einsum("bj,jkf->bkf", dofs, selection)
        if offsets is not None:
            poses = poses + torch.as_tensor(offsets, dtype=dtype, device=device)
        if dofs is not None and self._local_turns:
            poses = self.turn_locally(poses, dofs)
        return poses[:, :-1], poses[:, -1]

    def turn_locally(self, poses: torch.Tensor, dofs: torch.Tensor) -> torch.Tensor:
        """Poses (B, K + 1, 6) with the tilt DOFs of ``motion: local`` elements applied as turns about the
        elements' own axes (exact compositions, :func:`optics_twin.pose.turned_tilts`); dofs (B, D)."""
        rows = list(poses.unbind(1))
        for k, columns in self._local_turns:
            turns = torch.stack(
                [dofs[:, j] if j is not None else torch.zeros_like(dofs[:, 0]) for j in columns], dim=-1
            )
            tilts = turned_tilts(rows[k][:, 3:], turns)
            rows[k] = torch.cat([rows[k][:, :3], tilts], dim=-1)
        return torch.stack(rows, dim=1)

    def pose_tensors(self, dtype=torch.float64, device=None) -> tuple[torch.Tensor, torch.Tensor]:
        """The nominal poses of the mirrors and the detector, (K + 1, 6) mm and degrees, and the motion
        model as a (D, K + 1, 6) tensor: DOF vector ``dofs`` (B, D) puts the elements at
        ``nominal + einsum("bj,jkf->bkf", dofs, selection)``."""
        nominal = np.concatenate([self.nominal_poses, self.detector_pose[None]], axis=0)
        return (
            torch.as_tensor(nominal, dtype=dtype, device=device),
            torch.as_tensor(self._selection, dtype=dtype, device=device),
        )

    def trace(
        self,
        dofs=None,
        *,
        offsets=None,
        n_rays: int | None = None,
        seed: int | None = None,
        paths: bool = False,
        dtype=torch.float64,
        device=None,
    ) -> TraceResult:
        """Trace a batch of configurations; ``dofs`` (B, D) as in :meth:`state`, or None for nominal."""
        self.check_dtype(dtype)
        dofs_t = None if dofs is None else self._as_dofs(dofs, dtype, device)
        batch = 1 if dofs_t is None else dofs_t.shape[0]
        if offsets is not None and np.ndim(offsets) == 3:
            batch = max(batch, offsets.shape[0])
        origins, directions = self.rays(n_rays, seed, dtype, device)
        mirror_poses, detector_pose = self.poses(dofs_t, offsets, batch, dtype, device)
        mirrors = self.mirrors_at(dofs_t)
        result = trace(mirrors, self.detector, origins, directions, mirror_poses, detector_pose, paths)
        if self.centre == "chief_ray":  # the same poses, offsets included
            result.chief = self._chief_ray_landing(mirrors, mirror_poses, detector_pose)
        return result

    def _chief_ray_landing(self, mirrors, mirror_poses, detector_pose) -> tuple[torch.Tensor, torch.Tensor]:
        """``(u, v)`` (B,) mm where the source's chief ray meets the detector's plane at these poses."""
        origin, direction = self.chief_ray_start(mirror_poses.dtype, mirror_poses.device)
        result = trace(mirrors, self.detector, origin, direction, mirror_poses, detector_pose)
        return result.u[:, 0], result.v[:, 0]

    def chief_ray_start(self, dtype=torch.float64, device=None) -> tuple[torch.Tensor, torch.Tensor]:
        """The source's chief ray as a one-ray bundle: origin (3, 1) mm at ``source.position`` and unit
        direction (3, 1) along ``source.direction``, as the tracer takes rays."""
        direction = np.asarray(self.spec.source.direction, float)
        origin = torch.as_tensor(np.asarray(self.spec.source.position, float), dtype=dtype, device=device)[:, None]
        return origin, torch.as_tensor(direction / np.linalg.norm(direction), dtype=dtype, device=device)[:, None]

    def check_dtype(self, dtype) -> None:
        """Refuse a precision this beamline cannot be traced in: float32 on grazing-incidence optics."""
        if dtype in (torch.float64, torch.complex128):
            return
        fine = [m.name for m in self.mirrors if m.surface.needs_float64]
        if fine:
            raise BeamlineError(
                f"{self.path}: {', '.join(fine)} {'is a' if len(fine) == 1 else 'are'} grazing-incidence "
                f"surface{'s' if len(fine) > 1 else ''}: {dtype} cannot hold micrometre sags over metres of "
                "beam (measured on kb_synchrotron.yaml: the spot off by 2.0 um against its 1.6 um height; "
                "docs/physics.md, Precision): trace it in float64"
            )

    def mirrors_at(self, dofs: torch.Tensor | None, mirrors: list[Mirror] | None = None) -> list[Mirror]:
        """The elements with the shape DOFs of ``dofs`` (B, D) applied: each bender's number or slit gap
        becomes a (B,) tensor, nominal + offset (mm). ``mirrors``: the elements to start from (default the
        file's; calibration passes its fitted ones). Pose DOFs are not applied here (see :meth:`poses`)."""
        mirrors = list(self.mirrors if mirrors is None else mirrors)
        if dofs is None or not self._shape_dofs:
            return mirrors
        for j, k, field, target in self._shape_dofs:
            m = mirrors[k]
            if target == "aperture":
                m = replace(m, aperture=replace(m.aperture, **{field: getattr(m.aperture, field) + dofs[:, j]}))
            else:
                m = replace(m, surface=m.surface.with_shape(**{field: m.surface.shape()[field] + dofs[:, j]}))
            mirrors[k] = m
        return mirrors

    def spot(self, dofs=None, **kwargs) -> Spot:
        """Trace and reduce to the spot: state, ellipse, ray counts and losses per element.

        The spot's ``state`` is what the detector reports, after its readout model
        (``detector.readout``: scale and offset per component); the ellipse is the traced geometry.
        """
        result = self.trace(dofs, **kwargs)
        lost = result.lost_counts(self.element_names)
        return Spot(stats=self.read(result, dofs), launched=result.u.shape[-1], lost=lost, result=result)

    def scene(self, dofs=None, *, offsets=None, n_rays: int | None = None, seed: int | None = None) -> Scene:
        """One configuration (``dofs`` (D,) or (1, D), mm and degrees; ``offsets`` as for :meth:`poses`) traced
        with every ray's path, and the poses it was traced at: what the viewers draw, in one call."""
        dofs_t = None if dofs is None else self._as_dofs(np.atleast_2d(dofs), torch.float64, None)
        spot = self.spot(dofs_t, offsets=offsets, n_rays=n_rays, seed=seed, paths=True)
        mirrors, detector = self.poses(dofs_t, offsets)
        return Scene(spot, mirrors[0].detach().numpy(), detector[0].detach().numpy())

    def read(self, result: TraceResult, dofs=None, sensor=None) -> SpotStats:
        """The spot of a trace of this beamline at ``dofs`` (mm, degrees; for the readout's slopes) as the
        camera ``sensor`` reports it: ``(width, height)`` mm within the file's detector, or None for it."""
        stats = spot_stats(result.u, result.v, self.arrived_on(result, sensor), self.min_arrived(result.u.shape[-1]))
        if result.chief is not None:
            stats.state = centred_on(stats.state, stats.valid, *result.chief)
        stats.state = self.reported(stats.state, stats.valid, dofs)
        return stats

    def chief_ray_hit(self, dofs=None, batch: int = 1, dtype=torch.float64, device=None):
        """Where the source's chief ray (from ``source.position`` along ``source.direction``) meets the
        detector's plane, ``(u, v)`` each (B,) mm in its local x and y, at DOFs ``dofs`` (B, D) mm and
        degrees (None: nominal); the readout's centre when ``detector.readout.centre`` is ``chief_ray``."""
        dofs_t = None if dofs is None else self._as_dofs(dofs, dtype, device)
        mirror_poses, detector_pose = self.poses(dofs_t, None, batch, dtype, device)
        return self._chief_ray_landing(self.mirrors_at(dofs_t), mirror_poses, detector_pose)

    def state(
        self,
        dofs,
        *,
        n_rays: int | None = None,
        seed: int | None = None,
        dtype=torch.float64,
        device=None,
        flux: bool = False,
    ):
        """Spot states for a batch of DOF vectors: the twin's answer.

        Args:
            dofs: (n, D) offsets from nominal in :attr:`dof_names` order (mm, degrees); numpy or torch.
                A torch input keeps the autograd graph, so gradients of the state reach the DOFs.
            flux: also return the flux, the fraction of launched rays that reach the sensor (0-1), as a
                fifth column (it is given for lost beams too: how little arrived).
        Returns:
            ``(states, valid)``: (n, 4) ``[cx, cy, a, b]`` in mm on the detector (n, 5 with ``flux``), and
            (n,) bool, False where the beam is lost (those rows' first four columns are zero). numpy in,
            numpy out; torch in, torch out.
        """
        answers = self.state_on_sensors(dofs, [None], n_rays=n_rays, seed=seed, dtype=dtype, device=device, flux=flux)
        return answers[0]

    def state_on_sensors(
        self,
        dofs,
        sensors,
        *,
        n_rays: int | None = None,
        seed: int | None = None,
        dtype=torch.float64,
        device=None,
        flux: bool = False,
    ) -> list:
        """:meth:`state` as several cameras read it, for one trace: e.g. the real sensor inside the wider
        camera of :meth:`with_wider_camera`, where a spot it cuts still reads as the real camera reads it.

        Args:
            dofs: as in :meth:`state` (mm, degrees).
            sensors: per camera, its ``(width, height)`` in mm, centred where this file's detector is and
                no larger than it, or None for the file's own detector.
            flux: as in :meth:`state`, per camera.
        Returns:
            one ``(states, valid)`` per sensor, as :meth:`state` returns them.
        """
        n = n_rays or self.n_rays
        for sensor in sensors:
            self.check_sensor(sensor)

        width = 5 if flux else 4

        def traced(piece: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            result = self.trace(piece, n_rays=n, seed=seed, dtype=dtype, device=device)
            stats = [self.read(result, piece, sensor) for sensor in sensors]
            columns = [torch.cat([s.state, (s.arrived / n)[:, None]], -1) if flux else s.state for s in stats]
            return torch.cat(columns, dim=-1), torch.stack([s.valid for s in stats], dim=-1)

        piece = max(1, _MAX_RAYS_PER_CHUNK // n)
        states, valid = self.states_in_pieces(dofs, traced, piece, dtype, device, cameras=len(sensors), width=width)
        answers = [(states[..., width * k : width * (k + 1)], valid[..., k]) for k in range(len(sensors))]
        if isinstance(states, np.ndarray):
            answers = [(s.copy(), v.copy()) for s, v in answers]
        return answers

    def arrived_on(self, result: TraceResult, sensor) -> torch.Tensor:
        """The rays of ``result`` (a trace of this beamline) that the camera ``sensor`` catches: a
        ``(width, height)`` in mm no larger than the file's detector, or None for the detector itself."""
        if sensor is None:
            return result.arrived
        self.check_sensor(sensor)
        return result.arrived_within(*sensor)

    def check_sensor(self, sensor) -> None:
        """Refuse a camera ``(width, height)`` (mm) that a trace of this beamline cannot read (None: its own)."""
        if sensor is None:
            return
        width, height = (float(x) for x in sensor)
        if not (0 < width <= self.detector.width and 0 < height <= self.detector.height):
            raise ValueError(
                f"{self.path}: a camera read from this trace must lie within its detector "
                f"({self.detector.width:g} x {self.detector.height:g} mm), got {width:g} x {height:g} mm"
            )

    def states_in_pieces(
        self, dofs, states_of, piece: int, dtype=torch.float64, device=None, cameras: int | None = None, width: int = 4
    ):
        """:meth:`state`'s handling of its input and output around ``states_of``, a function from a
        (b, D) DOF tensor (mm, degrees; b <= ``piece``) to reported ``(states (b, 4) mm, valid (b,))``
        (or for several ``cameras``, ``(b, 4 * cameras)`` and ``(b, cameras)``): checks the DOFs, cuts the batch
        into pieces, joins the answers; numpy in, numpy out."""
        as_torch = isinstance(dofs, torch.Tensor)
        single = np.ndim(dofs) == 1
        dofs_t = self._as_dofs(dofs, dtype, device)
        if dofs_t.shape[0] == 0:  # an empty batch has an empty answer
            states_t = dofs_t.new_zeros((0, width * (cameras or 1)))
            valid_t = torch.zeros((0,) if cameras is None else (0, cameras), dtype=torch.bool, device=dofs_t.device)
            return (states_t, valid_t) if as_torch else (states_t.cpu().numpy(), valid_t.cpu().numpy())
        answers = [states_of(dofs_t[start : start + piece]) for start in range(0, dofs_t.shape[0], piece)]
        if len(answers) == 1:
            states_t, valid_t = answers[0]
        else:
            states_t, valid_t = torch.cat([a[0] for a in answers]), torch.cat([a[1] for a in answers])
        if single:
            states_t, valid_t = states_t[0], valid_t[0]
        if as_torch:
            return states_t, valid_t
        return states_t.detach().cpu().numpy(), valid_t.cpu().numpy()

    def reported(self, state: torch.Tensor, valid: torch.Tensor, dofs=None) -> torch.Tensor:
        """Traced spot states (B, 4) mm as the detector reports them, after its readout model
        (``detector.readout``: scale, offset, and slopes in the DOFs ``dofs`` (B, D), mm and degrees)."""
        slopes = self.readout_slopes if dofs is not None and self.readout_slopes.any() else None
        dofs_t = None if slopes is None else self._as_dofs(dofs, state.dtype, state.device)
        return apply_readout(state, valid, self.readout_scale, self.readout_offset, slopes, dofs_t)

    def _as_dofs(self, dofs, dtype, device) -> torch.Tensor:
        if isinstance(dofs, np.ndarray) and not dofs.flags.writeable:
            dofs = dofs.copy()
        dofs_t = torch.as_tensor(dofs, dtype=dtype, device=device)
        if dofs_t.ndim == 1:
            dofs_t = dofs_t[None]
        if dofs_t.ndim != 2 or dofs_t.shape[1] != len(self.dofs):
            raise ValueError(
                f"{self.path}: expected DOF vectors of shape (n, {len(self.dofs)}) in the order "
                f"{self.dof_names}, got {tuple(dofs_t.shape)}"
            )
        if not torch.isfinite(dofs_t).all():
            rows = torch.nonzero(~torch.isfinite(dofs_t).all(1)).flatten().tolist()
            raise ValueError(f"{self.path}: DOF offsets must be finite numbers (NaN or inf in rows {rows[:5]})")
        return dofs_t

    def matches(self, sha256: str) -> bool:
        """Whether a checkpoint's recorded beamline hash is this beamline: its physics hash, or (for
        checkpoints made before physics hashes) the SHA-256 of this file's bytes."""
        return sha256 in (self.sha256, self.file_sha256)

    def __repr__(self) -> str:
        return f"Beamline({self.name!r}, {len(self.mirrors)} mirrors, {len(self.dofs)} DOFs, path={self.path!r})"


_LATE_ELEMENT_FIELDS = ("along_beam", "grazing", "square_to_beam", "slope_error")
_LATE_DETECTOR_FIELDS = ("facing", "along_beam", "square_to_beam")


def physics_hash(spec: BeamlineSpec, profiles: list[str] | None = None) -> str:
    """SHA-256 of what the physics reads: the validated model without its name, description and
    calibration notes, so editing a comment or the description keeps agents and surrogates valid; and
    the digests of the height profiles its mirrors read from files (``profiles``), when there are any."""
    exclude: dict[str, Any] = {"name": True, "description": True, "calibration": True}
    # fields added later hash, when unset, as files written before they existed
    detector: dict[str, Any] = {f: True for f in _LATE_DETECTOR_FIELDS if getattr(spec.detector, f) is None}
    if spec.detector.readout is not None:
        late = {f: True for f in ("dof_slopes", "centre") if getattr(spec.detector.readout, f) is None}
        if late:
            detector["readout"] = late
    if detector:
        exclude["detector"] = detector
    unset = {k: {f for f in _LATE_ELEMENT_FIELDS if getattr(e, f, 0) is None} for k, e in enumerate(spec.elements)}
    unset = {k: fields for k, fields in unset.items() if fields}
    if unset:
        exclude["elements"] = unset
    if spec.source.waist_after is None:
        exclude["source"] = {"waist_after": True}
    model = spec.model_dump(mode="json", exclude=exclude, warnings=False)
    if profiles:
        model["height_profiles"] = list(profiles)
    return hashlib.sha256(json.dumps(model, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def apply_readout(
    state: torch.Tensor, valid: torch.Tensor, scale, offset, slopes=None, dofs: torch.Tensor | None = None
) -> torch.Tensor:
    """Reported states ``scale * state + offset + dofs @ slopes.T`` (per component; mm) where ``valid``,
    zeros elsewhere; ``slopes`` (4, D) mm per DOF unit, used with ``dofs`` (B, D) mm and degrees.

    With the identity readout (scale 1, offset 0, no slopes) the traced state is returned unchanged, bit
    for bit.
    """
    scale = np.asarray(scale, float) if not isinstance(scale, torch.Tensor) else scale
    offset = np.asarray(offset, float) if not isinstance(offset, torch.Tensor) else offset
    use_slopes = slopes is not None and dofs is not None
    if not isinstance(scale, torch.Tensor) and (scale == 1.0).all() and (offset == 0.0).all() and not use_slopes:
        return state
    scale_t = torch.as_tensor(scale, dtype=state.dtype, device=state.device)
    offset_t = torch.as_tensor(offset, dtype=state.dtype, device=state.device)
    reported = state * scale_t + offset_t
    if use_slopes:
        assert dofs is not None
        reported = reported + dofs @ torch.as_tensor(slopes, dtype=state.dtype, device=state.device).T
    return torch.where(valid[:, None], reported, torch.zeros_like(state))


def load(path: str | Path) -> Beamline:
    """Read, validate and build a beamline from its YAML file (raises :class:`BeamlineError`)."""
    spec, data = read_beamline(path)
    return Beamline(spec, str(path), data)
