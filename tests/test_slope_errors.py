"""Slope errors: a height profile on a mirror deflects each ray by twice its local slope, the hits lie on
the perturbed surface, the spline interpolates its samples as scipy's does, generated profiles have the
asked RMS slope, and bad profile files are named."""

import math

import numpy as np
import pytest
import torch
import yaml
from scipy.ndimage import map_coordinates

import optics_twin
from optics_twin.errors import BeamlineError
from optics_twin.schema import parse_beamline
from optics_twin.slope_errors import HeightProfile, generate_profile

THETA = 3e-3  # rad
WAVELENGTH = 40.0  # mm: the test profile's period along the mirror
AMPLITUDE = 2e-6  # mm (2 nm): slope amplitude 2 pi A / L = 0.31 urad


def flat_mirror(tmp_path, profile: np.ndarray | None, spacing=0.25, **extra):
    """A source, a plane mirror at 3 mrad (local y along the beam), a big detector; ``profile`` heights (nm)
    written to a CSV beside the file."""
    mirror = {
        "name": "m1",
        "type": "plane",
        "along_beam": 10_000,
        "grazing": {"angle": f"{THETA * 1e3} mrad", "towards": [0, 1, 0]},
        "aperture": {"width": 20, "height": 200},
        "fixed": True,
    }
    if profile is not None:
        np.savetxt(tmp_path / "m1.csv", profile[None], delimiter=",")
        mirror["slope_error"] = {"file": "m1.csv", "spacing": spacing, "height_unit": "nm", **extra}
    raw = {
        "name": "flat",
        "rays": 2048,
        "source": {
            "type": "synchrotron",
            "position": [0, 0, 0],
            "direction": [0, 0, 1],
            "size": ["1 um", "1 um"],
            "divergence": ["5 urad", "5 urad"],  # a 17 mm RMS footprint on the 200 mm mirror
        },
        "elements": [mirror],
        "detector": {"along_beam": 1000, "square_to_beam": {}, "width": 100, "height": 100},
    }
    path = tmp_path / "flat.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def sinusoid(n=801, spacing=0.25):
    y = (np.arange(n) - (n - 1) / 2) * spacing
    return AMPLITUDE * 1e6 * np.sin(2 * np.pi * y / WAVELENGTH)  # nm


def leaving_directions(beamline):
    result = beamline.trace(n_rays=2048, paths=True)
    return result, result.leaving[1][0]


def test_a_slope_error_deflects_each_ray_by_twice_its_slope(tmp_path):
    perfect = optics_twin.load(flat_mirror(tmp_path, None))
    bumpy = optics_twin.load(flat_mirror(tmp_path, sinusoid()))
    _, d0 = leaving_directions(perfect)
    result, d1 = leaving_directions(bumpy)
    assert result.arrived.all()
    # where each ray met the mirror, in its local frame (y along the beam)
    rotation = optics_twin.pose.rotation_matrix(torch.as_tensor(bumpy.nominal_poses[0, 3:])).numpy()
    hits = result.paths[0, :, 1].numpy() - bumpy.nominal_poses[0, :3]
    local_y = hits @ rotation[:, 1]
    slope = AMPLITUDE * 2 * np.pi / WAVELENGTH * np.cos(2 * np.pi * local_y / WAVELENGTH)  # rad
    normal = rotation[:, 2]
    turned = np.arcsin(np.clip((d1.numpy().T - d0.numpy().T) @ normal / 1.0, -1, 1))  # rad, in the plane
    # a slope s along the beam tilts the normal by s and the reflected ray by 2 s (projected on the normal:
    # the change of the ray's component along the normal is 2 s cos(theta))
    assert np.abs(turned - 2 * slope * math.cos(THETA)).max() < 2e-3 * 2 * np.abs(slope).max()
    assert np.abs(slope).max() > 1e-7


def test_hits_lie_on_the_perturbed_surface(tmp_path):
    bumpy = optics_twin.load(flat_mirror(tmp_path, sinusoid()))
    surface = bumpy.mirrors[0].surface
    result = bumpy.trace(n_rays=512, paths=True)
    rotation = optics_twin.pose.rotation_matrix(torch.as_tensor(bumpy.nominal_poses[0, 3:])).numpy()
    local = (result.paths[0, :, 1].numpy() - bumpy.nominal_poses[0, :3]) @ rotation
    x, y = torch.as_tensor(local[:, 0])[None], torch.as_tensor(local[:, 1])[None]
    height = surface.sag(x, y)[0].numpy()
    assert np.abs(local[:, 2] - height).max() < 1e-9  # mm
    assert np.abs(height).max() > 1e-6  # the nanometres are there


def test_the_spline_interpolates_its_samples_as_scipy_does():
    rng = np.random.default_rng(0)
    grid = rng.normal(size=(12, 9)) * 1e-6
    profile = HeightProfile.from_heights(grid, "y", (0.5, 2.0), (1.0, -3.0))
    # local points -> grid coordinates (rows along y, columns along x), grid centred at the centre
    gy = rng.uniform(0, 11, 200)
    gx = rng.uniform(0, 8, 200)
    x = 1.0 + (gx - 4.0) * 0.5
    y = -3.0 + (gy - 5.5) * 2.0
    ours = profile.height(torch.as_tensor(x), torch.as_tensor(y))[0].numpy()
    scipy_value = map_coordinates(grid, [gy, gx], order=3, mode="mirror")
    assert np.abs(ours - scipy_value).max() < 1e-15
    nodes = profile.height(torch.as_tensor(1.0 + (np.arange(9) - 4.0) * 0.5), torch.full((9,), -3.0 + 0.5 * 2))[0]
    assert np.abs(nodes.numpy() - grid[6]).max() < 1e-12  # mm: to spline_filter's own precision


def test_generated_profiles_have_the_asked_rms_slope_and_their_seed():
    a = generate_profile(0.5e-6, 2.0, 300.0, 1.0, seed=3)
    b = generate_profile(0.5e-6, 2.0, 300.0, 1.0, seed=3)
    c = generate_profile(0.5e-6, 2.0, 300.0, 1.0, seed=4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.sqrt(np.mean(np.gradient(a, 1.0) ** 2)) == pytest.approx(0.5e-6, rel=1e-12)
    assert abs(np.polyfit(np.arange(a.size), a, 1)[0]) < 1e-15  # no pitch error hidden in it


def test_the_profile_file_is_part_of_the_physics_hash(tmp_path):
    first = optics_twin.load(flat_mirror(tmp_path, sinusoid()))
    second = optics_twin.load(flat_mirror(tmp_path, 1.01 * sinusoid()))
    plain = optics_twin.load(flat_mirror(tmp_path, None))
    assert len({first.sha256, second.sha256, plain.sha256}) == 3


@pytest.mark.parametrize(
    ("heights", "extra", "field", "text"),
    [
        (np.ones(3), {}, "slope_error.file", "4 or more samples"),
        (np.array([0.0, 1.0, np.nan, 2.0, 3.0]), {}, "slope_error.file", "NaN"),
        (np.ones((5, 5)), {}, "slope_error.spacing", "needs [dx, dy]"),
    ],
)
def test_bad_profiles_are_named(tmp_path, heights, extra, field, text):
    path = flat_mirror(tmp_path, np.ones(8), **extra)
    if heights.ndim == 2:
        np.savetxt(tmp_path / "m1.csv", heights, delimiter=",")
    else:
        np.savetxt(tmp_path / "m1.csv", heights[None], delimiter=",")
    with pytest.raises(BeamlineError) as info:
        optics_twin.load(path)
    message = str(info.value)
    assert "element 'm1'" in message and f"field '{field}'" in message and text in message


def test_a_missing_profile_and_two_sources_are_refused(tmp_path):
    path = flat_mirror(tmp_path, np.ones(8))
    (tmp_path / "m1.csv").unlink()
    with pytest.raises(BeamlineError, match="no such file"):
        optics_twin.load(path)
    raw = yaml.safe_load(path.read_text())
    raw["elements"][0]["slope_error"]["rms_slope"] = "1 urad"
    with pytest.raises(BeamlineError, match="not both"):
        parse_beamline(raw, "two.yaml")


def test_the_example_beamline_focus_is_dominated_by_its_slope_error():
    path = "beamlines/toroid_slope_errors.yaml"
    with_error = optics_twin.load(path)
    raw = yaml.safe_load(open(path))
    del raw["elements"][0]["slope_error"]
    ideal = optics_twin.Beamline(parse_beamline(raw, path), path)
    zero = np.zeros((1, len(ideal.dofs)))
    (s_ideal,), (s_error,) = ideal.state(zero)[0], with_error.state(zero)[0]
    assert s_ideal[3] < 6e-3 < 15e-3 < s_error[3]  # vertical 2-sigma: ~5 um ideal, >15 um with 0.5 urad
    assert s_error[2] == pytest.approx(s_ideal[2], rel=0.05)  # horizontally the 1-D profile does nothing
