"""Triangle meshes of mirror surfaces, for display and cross-checks only (never for the traced physics).

A mesh is built with trimesh from the surface's own sag over its clear aperture: a polar grid for a
round aperture, a rectangular grid for a rectangle. Vertices are in the element's *local* frame (mm;
z = facing * sag, so the mesh sits where the tracer's surface is), to be placed by the element's pose.
Vertices lie exactly on the surface; between them the flat facets depart from it by the chord error,
about h^2 / (8 R) for a facet of size h on a radius R.
"""

from __future__ import annotations

import numpy as np
import trimesh

from optics_twin.apertures import CircularAperture
from optics_twin.tracer import Mirror


def _polar_grid(aperture: CircularAperture, rings: int, sectors: int) -> tuple[np.ndarray, np.ndarray]:
    radius = 0.5 * aperture.diameter
    r = np.repeat(np.linspace(radius / rings, radius, rings), sectors)
    theta = np.tile(np.linspace(0.0, 2 * np.pi, sectors, endpoint=False), rings)
    xy = np.concatenate([[[0.0, 0.0]], np.column_stack([r * np.cos(theta), r * np.sin(theta)])])
    faces = [[0, 1 + s, 1 + (s + 1) % sectors] for s in range(sectors)]
    for ring in range(rings - 1):
        inner, outer = 1 + ring * sectors, 1 + (ring + 1) * sectors
        for s in range(sectors):
            a, b = inner + s, inner + (s + 1) % sectors
            c, d = outer + s, outer + (s + 1) % sectors
            faces += [[a, c, d], [a, d, b]]
    return xy + np.asarray(aperture.center), np.asarray(faces)


def _rect_grid(aperture, nx: int, ny: int) -> tuple[np.ndarray, np.ndarray]:
    hx, hy = aperture.half_extent
    x, y = np.meshgrid(np.linspace(-hx, hx, nx), np.linspace(-hy, hy, ny), indexing="ij")
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return np.column_stack([x.ravel(), y.ravel()]) + np.asarray(aperture.center), faces


def mirror_mesh(mirror: Mirror, resolution: int = 24) -> trimesh.Trimesh:
    """The mirror's surface over its aperture, in its local frame (mm). ``resolution``: grid lines per axis."""
    if isinstance(mirror.aperture, CircularAperture):
        xy, faces = _polar_grid(mirror.aperture, rings=resolution, sectors=4 * resolution)
    else:
        xy, faces = _rect_grid(mirror.aperture, resolution + 1, resolution + 1)
    z = mirror.facing * np.asarray(mirror.surface.sag(xy[:, 0], xy[:, 1]), float)
    return trimesh.Trimesh(vertices=np.column_stack([xy, z]), faces=faces, process=False)


def detector_mesh(width: float, height: float) -> trimesh.Trimesh:
    """The sensor rectangle (mm) in the detector's local x-y plane."""
    hx, hy = 0.5 * width, 0.5 * height
    vertices = np.array([[-hx, -hy, 0.0], [hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0]])
    return trimesh.Trimesh(vertices=vertices, faces=np.array([[0, 1, 2], [0, 2, 3]]), process=False)


def optics_window(mirrors: np.ndarray, detector: np.ndarray, source: np.ndarray) -> tuple[float, float] | None:
    """The z range (mm) of the optics and the detector (poses (K, 6) and (6,), the source's position (3,)),
    when they fill less than a third of the beamline's length (an X-ray beamline: tens of metres of drift,
    then a metre of optics), else None: the region a drawing stretches across the beam."""
    z = np.r_[mirrors[:, 2], detector[2]]
    length = abs(detector[2] - source[2])
    if len(mirrors) == 0 or length <= 0 or (z.max() - z.min()) > length / 3:
        return None
    pad = 0.15 * max(z.max() - z.min(), 1.0)
    return z.min() - pad, z.max() + pad
