"""Whole-beamline physics against analytic optics: tilt deflection, focal lengths, spherical
aberration, one-axis cylinder focus, paraboloid collimation, Gaussian beam growth and moments."""

import math

import numpy as np
import pytest
import torch

from optics_twin.ellipse import spot_stats
from optics_twin.source import GaussianBeam, PointSource
from optics_twin.surfaces import Paraboloid, Sphere
from tests.conftest import collimated_onto, make_beamline


def fold_at_45(tilt_offset=0.0):
    """+z beam onto a plane mirror at 45 deg (normal in the y-z plane), reflected to -y, detector 500 mm on."""
    mirror = {
        "name": "m",
        "type": "plane",
        "pose": {"z": 100, "tilt_x": -45},
        "facing": "-z",
        "aperture": {"diameter": 25.4},
        "adjust": {"tilt_x": [-1, 1], "tilt_y": [-1, 1]},
    }
    return make_beamline(collimated_onto(mirror, {"y": -500, "z": 100, "tilt_x": 90}, waist=0.5))


def test_nominal_fold_sends_beam_to_detector_centre():
    beamline = fold_at_45()
    states, valid = beamline.state(np.zeros((1, 2)))
    assert valid.all() and np.abs(states[0, :2]).max() < 1e-4  # sampling error of 4096 rays, 0.1 um


@pytest.mark.parametrize("theta_deg", [0.01, 0.05, 0.2])
def test_tilt_theta_deflects_beam_by_two_theta(theta_deg):
    beamline = fold_at_45()
    states, _ = beamline.state(np.array([[theta_deg, 0.0]]))
    displacement = math.hypot(*states[0, :2])
    expected = 500.0 * math.tan(2 * math.radians(theta_deg))
    assert displacement == pytest.approx(expected, rel=1e-3)


def test_out_of_plane_tilt_deflects_by_two_theta_cos_incidence():
    # a tilt about an in-surface axis lying in the plane of incidence: deflection 2 theta cos(AOI)
    beamline = fold_at_45()
    theta = 0.05
    states, _ = beamline.state(np.array([[0.0, theta]]))
    expected = 500.0 * 2 * math.radians(theta) * math.cos(math.radians(45))
    assert math.hypot(*states[0, :2]) == pytest.approx(expected, rel=2e-3)


def axis_crossings(surface, heights, toward=-1.0):
    """Where rays parallel to the axis at ``heights`` (mm) cross the axis after one reflection (z, mm)."""
    h = torch.as_tensor(heights, dtype=torch.float64)
    o = torch.stack([torch.zeros_like(h), h, torch.full_like(h, 1000.0)])[None]
    d = torch.stack([torch.zeros_like(h), torch.zeros_like(h), torch.full_like(h, toward)])[None]
    t, hit = surface.intersect(o, d)
    assert hit.all()
    p = o + t[:, None] * d
    n = surface.normal(p)
    r = d - 2 * (d * n).sum(1, keepdim=True) * n
    s = -p[0, 1] / r[0, 1]
    return (p[0, 2] + s * r[0, 2]).numpy()


def test_sphere_focuses_collimated_beam_at_half_radius_with_spherical_aberration():
    radius = 500.0
    heights = np.array([0.01, 5.0, 10.0, 20.0, 40.0])
    z = axis_crossings(Sphere(radius=radius), heights)
    # exact: a ray at height h crosses at R - R / (2 cos(theta)), sin(theta) = h / R
    theta = np.arcsin(heights / radius)
    assert np.allclose(z, radius - radius / (2 * np.cos(theta)), atol=1e-9)
    assert z[0] == pytest.approx(radius / 2, abs=1e-6)  # paraxial focus
    # the known trend: longitudinal aberration grows as h^2 / (4 R) towards the mirror
    assert np.all(np.diff(z) < 0)
    assert radius / 2 - z[2] == pytest.approx(heights[2] ** 2 / (4 * radius), rel=0.01)


def test_sphere_beamline_best_focus_is_half_radius():
    radius = 600.0
    mirror = {
        "name": "m",
        "type": "concave",
        "radius": radius,
        "pose": {"z": 1000},
        "facing": "-z",
        "aperture": {"diameter": 25.4},
        "fixed": True,
    }
    sizes = {}
    for dz in (-4.0, -1.0, 0.0, 1.0, 4.0):
        bl = make_beamline(collimated_onto(mirror, {"z": 1000 - radius / 2 + dz}, waist=1.0, width=10))
        sizes[dz] = bl.spot().stats.state[0, 2].item()
    assert min(sizes, key=sizes.get) == 0.0
    assert sizes[0.0] < 1e-5  # a 1 mm beam at F/300: the geometric focus is far below a micron
    assert sizes[4.0] == pytest.approx(1.0 * 4.0 / (radius / 2), rel=0.01)  # defocus grows as w dz / f


def test_cylinder_focuses_one_axis_and_leaves_the_other():
    radius = 400.0
    mirror = {
        "name": "m",
        "type": "cylindrical",
        "radius": radius,
        "axis": "x",
        "pose": {"z": 1000},
        "facing": "-z",
        "aperture": {"diameter": 25.4},
        "fixed": True,
    }
    bl = make_beamline(collimated_onto(mirror, {"z": 1000 - radius / 2}, waist=2.0, width=10))
    a, b = bl.spot().stats.state[0, 2:].tolist()
    assert a == pytest.approx(2.0, rel=2e-3)  # along the axis: unchanged 1/e^2 radius of the collimated beam
    assert b < 1e-4  # across it: focused at R/2


def test_paraboloid_collimates_a_point_at_its_focus():
    f = 100.0
    parabola = Paraboloid(focal_length=f)
    # source at the focus, aimed at an off-axis patch (as system2's collimator is used)
    source = PointSource(position=(0, 0, f), direction=(0, 0.15, -1), half_angle=3.0, profile="uniform")
    o, d = (torch.as_tensor(a.T[None].copy()) for a in source.rays(2048))
    t, hit = parabola.intersect(o, d)
    assert hit.all()
    p = o + t[:, None] * d
    n = parabola.normal(p)
    r = d - 2 * (d * n).sum(1, keepdim=True) * n
    residual = torch.linalg.vector_norm(r[0, :2], dim=0)  # sin of the angle from the parent axis
    assert residual.max() < 1e-12 and torch.allclose(r[0, 2], torch.ones(2048, dtype=torch.float64))


def test_gaussian_beam_rays_grow_like_the_gaussian_beam():
    w0, theta_deg = 0.5, 0.05
    beam = GaussianBeam(position=(0, 0, 0), direction=(0, 0, 1), waist=w0, divergence=theta_deg)
    o, d = beam.rays(2**14)
    for z in (0.0, 300.0, 2000.0):
        s = (z - o[:, 2]) / d[:, 2]
        x = o[:, 0] + s * d[:, 0]
        expected = math.sqrt(w0**2 + (math.tan(math.radians(theta_deg)) * z) ** 2)
        assert 2 * x.std() == pytest.approx(expected, rel=2e-3)


def test_second_moments_recover_a_known_rotated_gaussian():
    rng = np.random.default_rng(7)
    major, minor, angle, centre = 0.6, 0.2, 30.0, (1.5, -0.7)  # 2-sigma semi-axes (mm), degrees
    c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    rot = np.array([[c, -s], [s, c]])
    cov = rot @ np.diag([(major / 2) ** 2, (minor / 2) ** 2]) @ rot.T
    pts = rng.multivariate_normal(centre, cov, size=200_000)
    u, v = (torch.as_tensor(pts[:, k][None]) for k in (0, 1))
    stats = spot_stats(u, v, torch.ones_like(u, dtype=torch.bool), min_rays=3)
    assert stats.valid.item()
    assert stats.state[0, :2].numpy() == pytest.approx(centre, abs=3e-3)
    assert stats.major.item() == pytest.approx(major, rel=5e-3)
    assert stats.minor.item() == pytest.approx(minor, rel=5e-3)
    assert stats.angle_deg.item() == pytest.approx(angle, abs=0.5)
    assert stats.state[0, 2].item() == pytest.approx(2 * math.sqrt(cov[0, 0]), rel=5e-3)
    assert stats.state[0, 3].item() == pytest.approx(2 * math.sqrt(cov[1, 1]), rel=5e-3)


def test_too_few_rays_is_beam_lost_not_nan():
    u = torch.zeros(2, 10, dtype=torch.float64)
    arrived = torch.zeros(2, 10, dtype=torch.bool)
    arrived[1, :2] = True
    stats = spot_stats(u, u, arrived, min_rays=3)
    assert not stats.valid.any()
    assert torch.isfinite(stats.state).all() and (stats.state == 0).all()


def test_a_beam_given_at_a_waist_downstream_converges_to_it():
    # waist_after s: the phase space is the waist's, s mm on, and the rays start on the source's plane, so
    # the 2-sigma radius is sqrt(w0^2 + (theta (z - s))^2) along z, smallest (w0) at z = s
    w0, theta_deg, s = 0.2, 0.05, 800.0
    raw = collimated_onto(
        {"name": "m", "type": "plane", "pose": {"z": 5000}, "aperture": {"diameter": 50}, "fixed": True},
        {"z": 0},
        waist=w0,
        divergence=theta_deg,
    )
    raw["source"]["waist_after"] = s
    o, d = (t.numpy().T for t in make_beamline(raw).rays(2**14))
    assert np.abs(o[:, 2]).max() < 1e-9  # every ray starts on the source's plane
    for z in (0.0, 400.0, s, 2000.0):
        x = o[:, 0] + (z - o[:, 2]) / d[:, 2] * d[:, 0]
        expected = math.sqrt(w0**2 + (math.tan(math.radians(theta_deg)) * (z - s)) ** 2)
        assert 2 * x.std() == pytest.approx(expected, rel=2e-3)


def test_the_chief_ray_readout_reports_where_the_axial_ray_lands():
    # a sphere used off-axis (beam 6 mm off its vertex, mirror tilted 5 deg): the beam's coma moves its
    # centroid away from the chief ray; readout.centre chief_ray reports the chief ray's hit, computed
    # here by hand from the law of reflection on the sphere
    mirror = {
        "name": "m",
        "type": "concave",
        "radius": 200.0,
        "pose": {"y": 6.0, "z": 300, "tilt_x": 5},
        "facing": "-z",
        "aperture": {"diameter": 40},
        "adjust": {"tilt_x": [-1, 1]},
    }
    raw = collimated_onto(mirror, {"y": 0, "z": 250}, waist=8.0)
    centroid = make_beamline(raw)
    raw["detector"]["readout"] = {"centre": "chief_ray"}
    chief = make_beamline(raw)
    for tilt in (0.0, 0.5):
        a = math.radians(5 + tilt)
        normal_axis = np.array([0.0, -math.sin(a), math.cos(a)])  # the sphere's axis; facing -z: centre at -R
        centre = np.array([0.0, 6.0, 300.0]) - 200.0 * normal_axis
        # the ray x = y = 0 along +z meets the sphere |p - centre| = R on its vertex side, beyond the centre
        b = -centre[2]
        c = centre @ centre - 200.0**2
        z = -b + math.sqrt(b * b - c)
        p = np.array([0.0, 0.0, z])
        n = (p - centre) / 200.0
        d = np.array([0.0, 0.0, 1.0]) - 2 * n[2] * n
        t = (250.0 - p[2]) / d[2]
        hit = p + t * d
        state, valid = chief.state(np.array([[tilt]]))
        assert valid[0] and state[0, 0] == pytest.approx(hit[0], abs=1e-9)
        assert state[0, 1] == pytest.approx(hit[1], abs=1e-9)
        moments, _ = centroid.state(np.array([[tilt]]))
        assert abs(moments[0, 1] - hit[1]) > 1e-3  # the centroid lies elsewhere: the option matters
        assert state[0, 2:] == pytest.approx(moments[0, 2:], abs=1e-12)  # the sizes are the same moments
        # set as a pose offset (the trace CLI's --set, the viewers), not a DOF: the same chief ray
        moved = chief.spot(offsets=chief.offsets_from_settings({"m.tilt_x": tilt})).stats.state[0].numpy()
        assert moved[:2] == pytest.approx(hit[:2], abs=1e-9)
