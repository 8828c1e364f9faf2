"""Grazing-incidence surfaces against closed forms and independent solvers.

A toroid with r -> infinity is the cylinder, with R = r the sphere; its hits lie on the torus as an
independent root finder (scipy's brentq on the implicit torus, not the explicit sag the tracer uses)
finds them; its gradients are those of finite differences. An ellipse images its source point onto its
other focus; a paraboloid collimates a point at its focus and focuses a parallel beam.
"""

import math

import numpy as np
import pytest
import torch
from scipy.optimize import brentq

from optics_twin.surfaces import Cylinder, Ellipsoid, EllipticCylinder, Paraboloidal, Sphere, Toroid
from optics_twin.surfaces.base import _dot

MIRROR = {"x": 20.0, "y": 150.0}  # half-sizes of a 300 mm long grazing mirror (mm)


def inside(x, y):
    return (x.abs() <= MIRROR["x"]) & (y.abs() <= MIRROR["y"])


def grazing_rays(theta_deg, distance=20_000.0, n=2000, seed=0, spread=2e-6, x_half=15.0):
    """Rays arriving along +y at grazing angle theta onto the vertex region, from ``distance`` mm upstream."""
    g = torch.Generator().manual_seed(seed)
    th = math.radians(theta_deg)
    o = torch.zeros(1, 3, n, dtype=torch.float64)
    o[:, 0] = (torch.rand(1, n, generator=g, dtype=torch.float64) * 2 - 1) * x_half
    o[:, 1] = -distance + torch.rand(1, n, generator=g, dtype=torch.float64) * 300 - 150
    o[:, 2] = distance * math.tan(th)
    d = torch.zeros(1, 3, n, dtype=torch.float64)
    d[:, 1], d[:, 2] = math.cos(th), -math.sin(th)
    d = d + spread * torch.randn(1, 3, n, generator=g, dtype=torch.float64)
    return o, d / d.norm(dim=1, keepdim=True)


def front_hits(surface, o, d):
    """Hit points, normals and the mask of rays that reach the mirror's face inside its aperture."""
    t, hit = surface.intersect(o, d, inside)
    p = o + t[:, None] * d
    n = surface.normal(p)
    return p, n, hit & inside(p[:, 0], p[:, 1]) & (_dot(d, n) < 0)


@pytest.mark.parametrize(
    ("toroid", "closed_form", "theta"),
    [
        (Toroid(R=100_000.0, r=1e16), Cylinder(radius=100_000.0, axis="x"), 0.2),  # meridional only
        (Toroid(R=1e16, r=50.0), Cylinder(radius=50.0, axis="y"), 0.2),  # sagittal only
        (Toroid(R=50_000.0, r=50_000.0), Sphere(radius=50_000.0), 3.0),
    ],
)
def test_toroid_limits_are_the_cylinder_and_the_sphere(toroid, closed_form, theta):
    o, d = grazing_rays(theta)
    p_t, n_t, ok_t = front_hits(toroid, o, d)
    p_c, n_c, ok_c = front_hits(closed_form, o, d)
    assert ok_t.float().mean() > 0.3
    assert torch.equal(ok_t, ok_c)
    assert (p_t - p_c).norm(dim=1)[ok_t].max() < 1e-9  # mm
    assert (n_t - n_c).norm(dim=1)[ok_t].max() < 1e-12


def torus_implicit(x, y, z, R, r):
    """The torus as the set of points at distance r from the circle of radius R - r about (0, 0, R)."""
    rho = math.hypot(y, z - R)
    return (rho - (R - r)) ** 2 + x * x - r * r


def test_toroid_hits_agree_with_an_independent_root_finder():
    R, r = 38_245.0, 62.0
    toroid = Toroid(R=R, r=r)
    o, d = grazing_rays(5.0, distance=10_000.0, n=300, spread=1e-4)
    p, _, ok = front_hits(toroid, o, d)
    assert ok.float().mean() > 0.5
    t_ours = ((p - o) * d).sum(1)
    worst = 0.0
    for k in torch.nonzero(ok[0]).flatten().tolist():
        oo, dd = o[0, :, k].numpy(), d[0, :, k].numpy()

        def g(t, oo=oo, dd=dd):
            x, y, z = oo + t * dd
            return torus_implicit(x, y, z, R, r)

        t_ref = brentq(g, t_ours[0, k].item() - 0.05, t_ours[0, k].item() + 0.05, xtol=1e-13, rtol=1e-15)
        worst = max(worst, abs(t_ref - t_ours[0, k].item()))
    assert worst < 1e-9  # mm along the ray, i.e. in the hit point


def test_toroid_gradients_are_the_implicit_ones():
    o, d = grazing_rays(0.3, n=40, x_half=2.0)
    R = torch.tensor([400_000.0], dtype=torch.float64, requires_grad=True)
    r = torch.tensor([80.0], dtype=torch.float64, requires_grad=True)
    o_req = o.clone().requires_grad_(True)
    t, hit = Toroid(R=R, r=r).intersect(o_req, d, inside)
    assert hit.all()
    grad_R, grad_r, grad_o = torch.autograd.grad(t.sum(), [R, r, o_req])

    def total(R_value, r_value, origins):
        surface = Toroid(R=torch.tensor([R_value], dtype=torch.float64), r=torch.tensor([r_value], dtype=torch.float64))
        return surface.intersect(origins, d, inside)[0].sum().item()

    fd_R = (total(400_000.0 + 1e-1, 80.0, o) - total(400_000.0 - 1e-1, 80.0, o)) / 2e-1
    fd_r = (total(400_000.0, 80.0 + 1e-5, o) - total(400_000.0, 80.0 - 1e-5, o)) / 2e-5
    up, down = o.clone(), o.clone()
    up[:, 2] += 1e-6
    down[:, 2] -= 1e-6
    fd_z = (total(400_000.0, 80.0, up) - total(400_000.0, 80.0, down)) / 2e-6
    assert grad_R.item() == pytest.approx(fd_R, rel=1e-5)
    assert grad_r.item() == pytest.approx(fd_r, rel=1e-5)
    assert grad_o[:, 2].sum().item() == pytest.approx(fd_z, rel=1e-6)


def test_a_ray_that_misses_a_toroid_is_lost_not_nan():
    toroid = Toroid(R=38_245.0, r=62.0)
    o = torch.tensor([[[0.0, 0.0, 100.0], [-1000.0, -1000.0, 0.0], [5.0, 5.0, 5.0]]], dtype=torch.float64)
    d = torch.tensor([[[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.01, 0.0]]], dtype=torch.float64)
    d = d / d.norm(dim=1, keepdim=True)  # along +y above the mirror (never descends), rising, off to the side
    t, hit = toroid.intersect(o, d, inside)
    assert not hit.any()
    assert torch.isfinite(t).all()


def focal_points(p_mm, q_mm, theta_rad):
    c, s = math.cos(theta_rad), math.sin(theta_rad)
    return np.array([0.0, -p_mm * c, p_mm * s]), np.array([0.0, q_mm * c, q_mm * s])


def rays_from(point, n=2000, seed=1, half=(5.0, 150.0)):
    """Rays from ``point`` to random points of the mirror's vertex plane."""
    g = np.random.default_rng(seed)
    targets = np.stack([g.uniform(-half[0], half[0], n), g.uniform(-half[1], half[1], n), np.zeros(n)])
    o = torch.as_tensor(np.broadcast_to(point[:, None], (3, n)).copy())[None]
    d = torch.as_tensor(targets)[None] - o
    return o, d / d.norm(dim=1, keepdim=True)


def reflected(surface, o, d):
    t, hit = surface.intersect(o, d, inside)
    p = o + t[:, None] * d
    n = surface.normal(p)
    return p, d - 2 * _dot(d, n)[:, None] * n, hit


def distance_to_point(p, r, point):
    w = torch.as_tensor(point)[None, :, None] - p
    return (w - _dot(w, r)[:, None] * r).norm(dim=1)


@pytest.mark.parametrize(("p_mm", "q_mm", "theta"), [(30_000.0, 1_000.0, 3e-3), (10_000.0, 1_000.0, 0.0873)])
def test_an_ellipsoid_images_its_source_onto_its_other_focus(p_mm, q_mm, theta):
    f1, f2 = focal_points(p_mm, q_mm, theta)
    p, r, hit = reflected(Ellipsoid(p=p_mm, q=q_mm, theta=math.degrees(theta)), *rays_from(f1))
    assert hit.all()
    assert distance_to_point(p, r, f2).max() < 1e-6  # mm


def test_an_elliptic_cylinder_focuses_in_the_meridional_plane_only():
    f1, f2 = focal_points(30_000.0, 1_000.0, 3e-3)
    p, r, hit = reflected(EllipticCylinder(p=30_000.0, q=1_000.0, theta=math.degrees(3e-3)), *rays_from(f1))
    assert hit.all()
    at_image = p + ((torch.as_tensor(f2)[1] - p[:, 1]) / r[:, 1])[:, None] * r  # where each ray crosses y = f2_y
    assert (at_image[:, 2] - f2[2]).abs().max() < 1e-6  # meridional (z) focus
    assert (at_image[:, 0]).abs().max() > 1.0  # sagittally it keeps diverging


def test_a_paraboloid_collimates_its_focus_and_focuses_a_parallel_beam():
    theta = 3e-3
    f1, f2 = focal_points(30_000.0, 2_000.0, theta)
    c, s = math.cos(theta), math.sin(theta)
    _, r, hit = reflected(Paraboloidal(theta=math.degrees(theta), p=30_000.0), *rays_from(f1))
    assert hit.all()
    assert (r - torch.tensor([0.0, c, s], dtype=torch.float64)[None, :, None]).norm(dim=1).max() < 1e-12

    o, _ = rays_from(f1)
    targets = o + (torch.as_tensor(-f1)[None, :, None])  # a parallel beam along the chief ray
    d = torch.tensor([0.0, c, -s], dtype=torch.float64)[None, :, None].expand_as(o).clone()
    g = np.random.default_rng(3)
    starts = torch.as_tensor(np.stack([g.uniform(-5, 5, 2000), g.uniform(-150, 150, 2000), np.zeros(2000)]))[None]
    starts = starts - 1000.0 * d
    p, r, hit = reflected(Paraboloidal(theta=math.degrees(theta), q=2_000.0), starts, d)
    assert targets.shape == starts.shape and hit.all()
    assert distance_to_point(p, r, f2).max() < 1e-6


def test_ellipsoid_radii_at_the_pole_are_coddingtons():
    p_mm, q_mm, theta = 30_000.0, 1_000.0, 3e-3
    surface = Ellipsoid(p=p_mm, q=q_mm, theta=math.degrees(theta))
    h = 1e-2  # mm: the sag's curvature from a central difference of heights in float64
    x = np.array([-h, 0.0, h])
    curvature_y = np.diff(surface.sag(np.zeros(3), x), 2)[0] / h**2
    curvature_x = np.diff(surface.sag(x, np.zeros(3)), 2)[0] / h**2
    assert 1 / curvature_y == pytest.approx(2 * p_mm * q_mm / ((p_mm + q_mm) * math.sin(theta)), rel=1e-6)
    assert 1 / curvature_x == pytest.approx(2 * p_mm * q_mm * math.sin(theta) / (p_mm + q_mm), rel=1e-6)
