"""X-ray beamline files: orientation from the beam, benders, slits, flux, local motion, units, bad input.

Checked against closed forms: a mirror oriented by ``grazing`` deflects the chief ray by twice its
angle; a toroid's bender moves the meridional focus as 1/p + 1/q = 2 / (R sin theta) predicts; a slit
passes the Gaussian fraction erf(w / (2 sqrt(2) sigma)) of a Gaussian beam; ``motion: local`` moves a
mirror along its own normal and about its own sagittal axis.
"""

import math

import numpy as np
import pytest
import torch
import yaml
from scipy.special import erf

import optics_twin
from optics_twin.errors import BeamlineError
from optics_twin.pose import rotation_matrix
from optics_twin.schema import parse_beamline
from tests.conftest import KB, REPO, committed

BLOP = REPO / "beamlines" / "kb_blop.yaml"


def build(raw, path="<test>"):
    return optics_twin.Beamline(parse_beamline(raw, path), path)


def single_toroid(R=400_000.0, theta_mrad=4.0, p=20_000.0, rays=4096):
    """A point-like source, one toroid at grazing theta, a detector far behind it."""
    return {
        "name": "toroid",
        "rays": rays,
        "source": {
            "type": "synchrotron",
            "position": [0, 0, 0],
            "direction": [0, 0, 1],
            "size": ["0.1 um", "0.1 um"],
            "divergence": ["1 urad", "1 urad"],  # a 5 mm footprint: paraxial
        },
        "elements": [
            {
                "name": "m1",
                "type": "toroidal",
                "R": R,
                "r": 1e9,
                "along_beam": p,
                "grazing": {"angle": f"{theta_mrad} mrad", "towards": [0, 1, 0]},
                "aperture": {"width": 20, "height": 300},
                "adjust": {"R": [-0.5 * R, 0.5 * R]},
            }
        ],
        "detector": {"along_beam": 5000, "square_to_beam": {}, "width": 50, "height": 50},
    }


def test_grazing_orientation_deflects_the_chief_ray_by_twice_the_angle():
    beamline = committed("kb_synchrotron")
    directions = beamline.beam_directions()  # arriving at slit, m1, m2, camera
    theta = 3e-3
    assert math.acos(np.clip(directions[1] @ directions[2], -1, 1)) == pytest.approx(2 * theta, rel=1e-9)
    assert math.acos(np.clip(directions[2] @ directions[3], -1, 1)) == pytest.approx(2 * theta, rel=1e-9)
    assert directions[2][1] > 0 and directions[3][0] > directions[2][0]  # m1 deflects up, m2 towards +x
    # the chief ray meets each mirror at its pole: the local origin, where p and q are measured from
    result = beamline.trace(n_rays=16, paths=True)
    source = torch.zeros(3, 1, dtype=torch.float64)
    chief = optics_twin.tracer.trace(
        beamline.mirrors,
        beamline.detector,
        source,
        torch.tensor([[0.0], [0.0], [1.0]], dtype=torch.float64),
        torch.as_tensor(beamline.nominal_poses[None]),
        torch.as_tensor(beamline.detector_pose[None]),
        record_paths=True,
    )
    assert result.arrived.any()
    poles = chief.paths[0, 0, 1:4].numpy()
    assert np.abs(poles - beamline.nominal_poses[:, :3]).max() < 1e-9
    assert abs(chief.u[0, 0].item()) < 1e-9 and abs(chief.v[0, 0].item()) < 1e-9  # on the camera's centre


def meridional_waist(beamline, dofs):
    """Distance (mm) behind the mirror where the rays' vertical spread is smallest (least squares)."""
    result = beamline.trace(torch.as_tensor(dofs, dtype=torch.float64)[None])
    points, directions = result.leaving
    pole = torch.as_tensor(beamline.nominal_poses[0, :3])
    chief = torch.as_tensor(beamline.beam_directions()[1])
    up = torch.linalg.cross(torch.tensor([1.0, 0.0, 0.0], dtype=torch.float64), chief)
    along = (points[0].T - pole) @ chief
    height = (points[0].T - pole) @ up
    slope_h, slope_a = directions[0].T @ up, directions[0].T @ chief
    # height at distance s along the chief ray: h + (s - along) * slope_h / slope_a
    k = slope_h / slope_a
    h0 = height - along * k
    return float(-((h0 - h0.mean()) * (k - k.mean())).sum() / ((k - k.mean()) ** 2).sum())


@pytest.mark.parametrize("offset", [-100_000.0, 0.0, 150_000.0])
def test_a_toroid_bender_moves_the_focus_as_the_mirror_equation_says(offset):
    p, theta, R = 20_000.0, 4e-3, 400_000.0
    beamline = build(single_toroid(R=R, p=p))
    bent = R + offset
    q = 1.0 / (2.0 / (bent * math.sin(theta)) - 1.0 / p)
    assert meridional_waist(beamline, [offset]) == pytest.approx(q, rel=2e-4)


def test_a_slit_passes_the_gaussian_fraction_and_its_centre_moves_the_cut():
    raw = yaml.safe_load(KB.read_text())
    raw["rays"] = 16384
    raw["elements"][0]["aperture"] = {"width": 1.0, "height": 50.0}  # cut horizontally only
    raw["elements"][1]["aperture"] = {"width": 50, "height": 5000}  # mirrors catch everything passed
    raw["elements"][2]["aperture"] = {"width": 50, "height": 5000}
    raw["detector"].update(width=50, height=50)
    beamline = build(raw)
    sigma = math.hypot(0.1, 28_000 * 2e-5)  # the beam's RMS width at the slit (mm)
    names = beamline.dof_names
    dofs = np.zeros((3, len(names)))
    dofs[1, names.index("slit.width")] = -0.5  # a 0.5 mm gap
    dofs[2, names.index("slit.x")] = 0.4  # the 1 mm gap moved by 0.4 mm
    states, valid = beamline.state(dofs, flux=True)
    assert valid.all()
    assert states[0, 4] == pytest.approx(erf(0.5 / (math.sqrt(2) * sigma)), abs=3e-3)
    assert states[1, 4] == pytest.approx(erf(0.25 / (math.sqrt(2) * sigma)), abs=3e-3)
    moved = 0.5 * (erf(0.9 / (math.sqrt(2) * sigma)) + erf(0.1 / (math.sqrt(2) * sigma)))
    assert states[2, 4] == pytest.approx(moved, abs=3e-3)
    assert abs(states[2, 0]) > 10 * abs(states[0, 0])  # the cut's centre moved the spot's centroid


def test_flux_is_the_fraction_of_launched_rays_on_the_sensor():
    beamline = committed("kb_synchrotron")
    states, valid = beamline.state(np.zeros((1, len(beamline.dofs))), flux=True)
    spot = beamline.spot(np.zeros((1, len(beamline.dofs))))
    assert states.shape == (1, 5)
    assert states[0, 4] == pytest.approx(float(spot.stats.arrived[0]) / spot.launched)
    plain, _ = beamline.state(np.zeros((1, len(beamline.dofs))))
    assert np.array_equal(plain, states[:, :4])


def test_local_motion_moves_a_mirror_along_and_about_its_own_axes():
    beamline = committed("kb_synchrotron")
    names = beamline.dof_names
    k = 1  # m1
    nominal = torch.as_tensor(beamline.nominal_poses[k])
    rotation = rotation_matrix(nominal[3:]).numpy()
    dofs = np.zeros(len(names))
    dofs[names.index("m1.z")] = 0.2
    poses, _ = beamline.poses(torch.as_tensor(dofs)[None])
    shift = (poses[0, k, :3] - nominal[:3]).numpy()
    assert np.abs(shift - 0.2 * rotation[:, 2]).max() < 1e-12  # along the mirror's normal
    pitch = 0.003  # degrees
    dofs[:] = 0
    dofs[names.index("m1.tilt_x")] = pitch
    poses, _ = beamline.poses(torch.as_tensor(dofs)[None])
    turned = rotation_matrix(poses[0, k, 3:]).numpy()
    expected = rotation @ rotation_matrix(torch.tensor([pitch, 0.0, 0.0], dtype=torch.float64)).numpy()
    assert np.abs(turned - expected).max() < 1e-12  # an exact turn about its own sagittal axis
    assert (poses[0, k, :3] - nominal[:3]).abs().max().item() == 0.0
    # m2 deflects horizontally: its tilt_y is 89.8 degrees, where a linear change of the tilts is wrong
    k = 2
    rotation = rotation_matrix(torch.as_tensor(beamline.nominal_poses[k, 3:])).numpy()
    dofs[:] = 0
    dofs[names.index("m2.tilt_x")] = pitch
    poses, _ = beamline.poses(torch.as_tensor(dofs)[None])
    turned = rotation_matrix(poses[0, k, 3:]).numpy()
    expected = rotation @ rotation_matrix(torch.tensor([pitch, 0.0, 0.0], dtype=torch.float64)).numpy()
    assert abs(beamline.nominal_poses[k, 4]) > 89 and np.abs(turned - expected).max() < 1e-12


def test_numbers_with_units_are_mm_and_degrees():
    raw = single_toroid()
    raw["elements"][0]["along_beam"] = "20 m"
    raw["elements"][0]["R"] = "400 m"
    a, b = build(raw), build(single_toroid())
    assert a.sha256 == b.sha256
    assert a.mirrors[0].surface.R == 400_000.0
    raw["elements"][0]["grazing"]["angle"] = "0.2291831 deg"
    assert build(raw).nominal_poses[0, 3] == pytest.approx(b.nominal_poses[0, 3], abs=1e-6)


BAD = {
    "toroid R <= 0": (lambda e: e.update(R=-5), "field 'R'", "greater than 0"),
    "toroid r = 0": (lambda e: e.update(r=0), "field 'r'", "greater than 0"),
    "grazing angle 0": (lambda e: e["grazing"].update(angle=0), "field 'grazing.angle'", "greater than 0"),
    "a length for an angle": (lambda e: e["grazing"].update(angle="3 mm"), "grazing.angle", "unit of length"),
    "unknown unit": (lambda e: e.update(R="3 parsecs"), "field 'R'", "unknown unit"),
    "bender turns it convex": (lambda e: e.update(adjust={"R": [-500_000, 0]}), "adjust.R.range", "must stay > 0"),
    "tilts with grazing": (lambda e: e.update(pose={"tilt_x": 1}), "pose.tilt_x", "tilts come from the beam"),
    "towards along the beam": (lambda e: e["grazing"].update(towards=[0, 0, 1]), "grazing.towards", "along the beam"),
    "unknown DOF": (lambda e: e.update(adjust={"q": [-1, 1]}), "adjust.q", "'R' or 'r'"),
}


@pytest.mark.parametrize("case", BAD)
def test_bad_xray_input_names_the_element_and_the_field(case):
    change, field, text = BAD[case]
    raw = single_toroid()
    change(raw["elements"][0])
    with pytest.raises(BeamlineError) as info:
        build(raw, "bad.yaml")
    message = str(info.value)
    assert "bad.yaml" in message and "element 'm1'" in message and field in message and text in message


def test_bad_ellipse_paraboloid_and_slit_input():
    raw = yaml.safe_load(KB.read_text())
    raw["elements"][1]["theta"] = 0
    with pytest.raises(BeamlineError, match=r"element 'm1' \(elements\[1\]\), field 'theta'"):
        build(raw)
    raw = yaml.safe_load(KB.read_text())
    raw["elements"][1].update(type="paraboloidal")
    with pytest.raises(BeamlineError, match="exactly one of p"):
        build(raw)
    raw = yaml.safe_load(KB.read_text())
    raw["elements"][0]["aperture"] = {"diameter": 1.0}
    with pytest.raises(BeamlineError, match="slit's aperture is its rectangular opening"):
        build(raw)
    raw = yaml.safe_load(KB.read_text())
    raw["elements"][2]["adjust"]["q"] = [-900, 0]
    with pytest.raises(BeamlineError, match="adjust.q.range"):
        build(raw)


def test_the_compiled_tracer_refuses_shape_dofs():
    from optics_twin.compiled import CompiledStates

    with pytest.raises(BeamlineError, match="shape DOFs"):
        CompiledStates(optics_twin.load(BLOP))


def test_float32_is_refused_on_grazing_optics_and_says_why():
    beamline = committed("kb_synchrotron")
    with pytest.raises(BeamlineError, match="m1, m2 are grazing-incidence surfaces.*float64"):
        beamline.state(np.zeros((1, len(beamline.dofs))), dtype=torch.float32)
    paper = committed("system1")  # normal-incidence optics stay allowed
    states, valid = paper.state(np.zeros((1, len(paper.dofs))), dtype=torch.float32)
    assert valid.all()


@pytest.mark.slow
def test_the_agent_trains_and_the_environment_steps_on_an_x_ray_beamline(tmp_path, capsys):
    """The paper's agent and environment take an X-ray beamline unchanged: benders, slits and local
    motion are DOFs like any other (a tiny training run, its checkpoint evaluated)."""
    import json

    from rl.evaluate import main as evaluate_main
    from rl.train import train
    from tests.conftest import tiny_train_config

    train(tiny_train_config(tmp_path / "run", beamline=str(KB)))
    best = tmp_path / "run" / "best.pt"
    assert best.exists()
    args = [str(best), "--episodes", "8", "--max-steps", "5", "--seed", "0", "--json", "--out", str(tmp_path / "e.csv")]
    assert evaluate_main(args) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["episodes"] == 8 and 0.0 <= summary["coverage"] <= 1.0


def test_the_ophyd_devices_move_benders_and_slits_and_read_the_flux():
    from optics_twin.devices import SimulatedBeamline

    sim = SimulatedBeamline.from_yaml(KB, exact=True)
    assert sim.motors["m1.q"].egu == "mm" and sim.motors["m1.q"].limits == (-100.0, 100.0)
    sim.camera.trigger()
    full = sim.camera.flux.get()
    sim.motors["slit.width"].set(-0.3).wait(timeout=5)  # close the horizontal gap from 0.7 to 0.4 mm
    sim.camera.trigger()
    assert 0 < sim.camera.flux.get() < full
    states, _ = sim.beamline.state(sim.camera.dofs()[None], flux=True)
    assert sim.camera.flux.get() == pytest.approx(states[0, 4])


def test_the_environment_reports_the_flux_beside_the_papers_four_numbers():
    import gymnasium

    import optics_twin  # noqa: F401  (registers the environment)

    env = gymnasium.make("optics_twin/BeamlineAlign-v0", beamline=str(KB), backend="raytrace")
    obs, _ = env.reset(seed=0)
    assert obs["achieved_goal"].shape == (4,)
    _, _, _, _, info = env.step(np.zeros(env.action_space.shape, np.float32))
    dofs = info["dofs"]
    states, _ = committed("kb_synchrotron").state(dofs[None], flux=True)
    assert info["flux"] == pytest.approx(states[0, 4])


def test_an_aligners_episodes_record_the_flux_of_every_reading():
    from optics_twin.backends import RaytraceBackend
    from rl.aligners import ModelAligner, run_aligner
    from rl.env import AlignmentTask
    from rl.evaluate import evaluation_pairs

    beamline = committed("kb_synchrotron")
    task = AlignmentTask(RaytraceBackend(beamline))
    pairs = evaluation_pairs(task, 3, seed=0)
    result = run_aligner(ModelAligner(beamline), task, pairs, max_steps=3, epsilon=1e-4)
    assert result.flux is not None and result.flux.shape == (3, 4)
    last = result.dofs[np.arange(3), result.steps.clip(max=3)]
    states, _ = beamline.state(last, flux=True)
    measured = result.flux[np.arange(3), result.steps.clip(max=3)]
    assert np.allclose(measured[np.isfinite(measured)], states[np.isfinite(measured), 4])


@pytest.mark.parametrize(
    "shape", [{"type": "concave", "radius": 400_000.0}, {"type": "cylindrical", "radius": 400_000.0, "axis": "x"}]
)
def test_a_sphere_or_a_meridional_cylinder_at_grazing_focuses_at_r_sin_theta_over_two(shape):
    """docs/beamline-yaml.md: at grazing angle theta the meridional focal length is R sin(theta) / 2 (not R/2)."""
    p, theta, R = 20_000.0, 4e-3, 400_000.0
    raw = single_toroid(R=R, p=p)
    mirror = raw["elements"][0]
    for key in ("R", "r", "adjust"):
        mirror.pop(key)
    mirror.update(shape, adjust={"tilt_x": [-0.01, 0.01]})
    beamline = build(raw)
    q = 1.0 / (2.0 / (R * math.sin(theta)) - 1.0 / p)  # the mirror equation with f = R sin(theta) / 2 = 800 mm
    assert meridional_waist(beamline, [0.0]) == pytest.approx(q, rel=2e-4)
