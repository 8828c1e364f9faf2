"""The sequential ray tracer: source rays -> each mirror in order -> the detector plane.

For every configuration in a batch and every ray: carry the ray into the element's face frame, find
its exact intersection with the surface, test the aperture and that it arrives on the reflective
side, reflect it (d' = d - 2 (d . n) n) and carry it back to the global frame; a slit only tests its
opening and passes the ray on unchanged. A ray that
misses a surface, falls outside an aperture or reaches a mirror from behind is lost at that element;
one that misses the detector area is lost at the detector. Lost rays are carried along with finite
numbers so that nothing downstream sees a NaN, and they never count in the spot.

One function, written once in torch: batched over B configurations x N rays, on any device and
dtype, differentiable with respect to the poses. Lengths are mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from optics_twin.apertures import Aperture
from optics_twin.pose import pose_to_frame, to_global, to_local, vectors_to_global, vectors_to_local
from optics_twin.surfaces import Plane, Surface, _dot


@dataclass(frozen=True)
class Mirror:
    """What the tracer needs of one element: its shape, clear aperture and which way it faces (+1/-1)."""

    name: str
    surface: Surface
    aperture: Aperture
    facing: float = 1.0


@dataclass(frozen=True)
class DetectorPlane:
    """The sensor: a ``width`` x ``height`` (mm) rectangle in its local x-y plane, centred on its origin."""

    name: str
    width: float
    height: float
    facing: float = 0.0  # +1 / -1: the sensitive side looks to local +z / -z (light from behind is lost); 0: either


@dataclass
class TraceResult:
    """Where the rays of each configuration ended up.

    ``u``, ``v``: (B, N) hit coordinates on the detector's local x and y (mm; meaningful where
    ``arrived``). ``arrived``: (B, N) bool. ``lost_at``: (B, N) int, the index of the element where
    the ray was lost, ``len(mirrors)`` for the detector and -1 for arrived rays. ``paths``: when asked,
    (B, N, len(mirrors) + 2, 3) global points (source, each mirror, detector), mm; after a ray is lost
    its later points repeat the last reached one.
    """

    u: torch.Tensor
    v: torch.Tensor
    arrived: torch.Tensor
    lost_at: torch.Tensor
    paths: torch.Tensor | None = None
    directions: torch.Tensor | None = None  # with paths: (B, N, K + 1, 3) leaving the source and each element
    why: torch.Tensor | None = None  # (B, N) int: the reason of each loss, a key of LOSS_REASONS (0: not lost)
    incoming_z: torch.Tensor | None = None  # (B, N): each ray's direction along the detector's local z
    leaving: tuple[torch.Tensor, torch.Tensor] | None = None  # (B, 3, N) points and directions after the last mirror
    chief: tuple[torch.Tensor, torch.Tensor] | None = None  # (B,) u, v of the source's chief ray, traced alike, mm

    def lit_side(self, index: int = 0) -> str | None:
        """Which side of the detector the light that reached its plane came from: "+z", "-z" or None."""
        if self.incoming_z is None or self.why is None:
            return None
        reached = self.arrived[index] | (self.why[index] == 5)
        if not reached.any():
            return None
        return "+z" if float(self.incoming_z[index][reached].mean()) < 0 else "-z"

    def lost_reasons(self, names: list[str], index: int = 0) -> dict[str, dict[str, int]]:
        """For configuration ``index``: element -> {reason: rays}, for the elements that lost rays."""
        out = {}
        for k, name in enumerate(names):
            here = self.lost_at[index] == k
            if here.any():
                reasons = self.why[index][here] if self.why is not None else torch.zeros(int(here.sum()))
                out[name] = {LOSS_REASONS[int(r)]: int((reasons == r).sum()) for r in torch.unique(reasons)}
        return out

    def arrived_within(self, width: float, height: float) -> torch.Tensor:
        """(B, N) bool: the rays a smaller sensor, ``width`` x ``height`` (mm) centred where the traced
        one is, would have caught. The same as tracing with that sensor, for one trace's cost."""
        return self.arrived & (self.u.abs() <= 0.5 * width) & (self.v.abs() <= 0.5 * height)

    def lost_counts(self, names: list[str]) -> dict[str, torch.Tensor]:
        """Rays lost at each element and the detector, (B,) each, keyed by ``names`` (mirrors + detector)."""
        return {name: (self.lost_at == k).sum(-1) for k, name in enumerate(names)}


LOSS_REASONS = {
    0: "lost",
    1: "missed the surface",
    2: "outside the aperture",
    3: "reached the back of the mirror",
    4: "missed the sensor",
    5: "reached the back of the sensor",
    6: "blocked by the slit",
}


def _face_frame(pose: torch.Tensor, facing: float) -> tuple[torch.Tensor, torch.Tensor]:
    rotation, origin = pose_to_frame(pose)
    if facing < 0:  # face frame = local frame with z flipped; reflections and dot products are unchanged
        rotation = rotation * rotation.new_tensor([1.0, 1.0, -1.0])
    return rotation, origin


def trace(
    mirrors: list[Mirror],
    detector: DetectorPlane,
    origins: torch.Tensor,
    directions: torch.Tensor,
    mirror_poses: torch.Tensor,
    detector_pose: torch.Tensor,
    record_paths: bool = False,
) -> TraceResult:
    """Trace rays through ``mirrors`` in order and onto the ``detector``.

    Args:
        origins, directions: (3, N) or (B, 3, N) ray starts (mm) and unit directions, global frame.
        mirror_poses: (B, K, 6) each mirror's pose (mm, degrees), K = len(mirrors).
        detector_pose: (B, 6) the detector's pose (mm, degrees).
        record_paths: also return every ray's points (for drawing).
    """
    batch = mirror_poses.shape[0]
    n_rays = origins.shape[-1]
    o = origins.expand(batch, 3, n_rays)
    d = directions.expand(batch, 3, n_rays)
    alive = torch.ones(batch, n_rays, dtype=torch.bool, device=o.device)
    lost_at = torch.full((batch, n_rays), -1, dtype=torch.int64, device=o.device)
    why = torch.zeros((batch, n_rays), dtype=torch.int64, device=o.device)
    points = [o] if record_paths else None
    headings = [d] if record_paths else None

    for k, mirror in enumerate(mirrors):
        rotation, origin = _face_frame(mirror_poses[:, k], mirror.facing)
        o_local = to_local(o, rotation, origin)
        d_local = vectors_to_local(d, rotation)
        t, hit = mirror.surface.intersect(o_local, d_local, mirror.aperture.contains)
        p = o_local + t[:, None] * d_local
        inside = mirror.aperture.contains(p[:, 0], p[:, 1])
        if mirror.surface.reflects:
            n = mirror.surface.normal(p)
            d_dot_n = _dot(d_local, n)
            ok = hit & (d_dot_n < 0) & inside
            reason = torch.where(~hit, 1, torch.where(~inside, 2, 3))
            d_new = vectors_to_global(d_local - 2.0 * d_dot_n[:, None] * n, rotation)
        else:  # a slit: rays inside the opening pass unchanged
            ok = hit & inside
            reason = torch.where(~hit, 1, 6)
            d_new = d
        lost_here = alive & ~ok
        why = torch.where(lost_here, reason, why)
        lost_at = torch.where(lost_here, k, lost_at)
        reached = alive & hit
        alive = alive & ok
        o_new = to_global(p, rotation, origin)
        if points is not None:
            points.append(torch.where(reached[:, None], o_new, points[-1]))
        o = o_new
        d = d_new
        if headings is not None:
            headings.append(d)

    leaving = (o, d)
    rotation, origin = pose_to_frame(detector_pose)
    o_local = to_local(o, rotation, origin)
    d_local = vectors_to_local(d, rotation)
    t, hit = Plane().intersect(o_local, d_local)
    u = o_local[:, 0] + t * d_local[:, 0]
    v = o_local[:, 1] + t * d_local[:, 1]
    in_area = hit & (u.abs() <= 0.5 * detector.width) & (v.abs() <= 0.5 * detector.height)
    from_behind = d_local[:, 2] * detector.facing > 0  # never, for a two-sided sensor (facing 0)
    on_sensor = in_area & ~from_behind
    why = torch.where(alive & ~on_sensor, torch.where(in_area, 5, 4), why)
    lost_at = torch.where(alive & ~on_sensor, len(mirrors), lost_at)
    if points is not None:
        end = to_global(o_local + t[:, None] * d_local, rotation, origin)
        points.append(torch.where((alive & hit)[:, None], end, points[-1]))
    alive = alive & on_sensor

    recorded = torch.stack(points, dim=1).permute(0, 3, 1, 2) if points is not None else None
    turned = torch.stack(headings, dim=1).permute(0, 3, 1, 2) if headings is not None else None
    return TraceResult(
        u=u,
        v=v,
        arrived=alive,
        lost_at=lost_at,
        paths=recorded,
        directions=turned,
        why=why,
        incoming_z=d_local[:, 2],
        leaving=leaving,
    )
