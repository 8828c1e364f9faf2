"""Calibration: the motion and readout models in the schema, the differentiable model against the tracer,
recovery of known errors from samples of a perturbed twin, the written file, and bad input."""

import copy

import numpy as np
import pytest
import torch
import yaml

import optics_twin
from optics_twin.calibrate import FitSettings, calibrate, read_dataset
from optics_twin.calibrate.__main__ import main as calibrate_main
from optics_twin.calibrate.model import CalibrationModel, jacobian
from optics_twin.reference import Dataset
from optics_twin.schema import BeamlineError, parse_beamline
from tests.conftest import KB, REPO, SYSTEM1, SYSTEM2, committed, make_beamline


def raw_of(path):
    return yaml.safe_load(path.read_text())


def test_identity_motion_and_readout_reproduce_the_plain_file_bit_for_bit():
    raw = raw_of(SYSTEM1)
    plain = make_beamline(raw)
    explicit = copy.deepcopy(raw)
    for element in explicit["elements"]:
        if element.get("adjust"):
            element["motion"] = {"matrix": np.eye(6).tolist()}
    explicit["detector"]["readout"] = {"scale": [1, 1, 1, 1], "offset": [0, 0, 0, 0]}
    dofs = np.random.default_rng(0).uniform(*plain.dof_bounds, (32, 12))
    a, va = plain.state(dofs)
    b, vb = make_beamline(explicit).state(dofs)
    assert np.array_equal(a, b) and np.array_equal(va, vb)


def test_a_motion_matrix_moves_the_pose_numbers_its_column_names():
    """A motor named x that really moves the mirror along y and turns it about x, as a stage mounted
    at an angle does: its state equals the plain file moved along y and tilted by hand."""
    raw = raw_of(SYSTEM1)
    matrix = np.eye(6)
    matrix[:, 0] = [0.0, 0.8, 0.0, 0.02, 0.0, 0.0]  # per mm of the x motor: 0.8 mm in y, 0.02 deg about x
    raw["elements"][1]["motion"] = {"matrix": matrix.tolist()}
    moved = make_beamline(raw)
    plain = make_beamline(raw_of(SYSTEM1))
    dofs = np.zeros((1, 12))
    dofs[0, moved.dof_names.index("m1.x")] = 0.5
    by_motor, _ = moved.state(dofs)
    offsets = plain.offsets_from_settings({"m1.y": 0.4, "m1.tilt_x": 0.01})
    by_hand = plain.spot(offsets=offsets).stats.state.numpy()
    assert np.allclose(by_motor, by_hand, atol=1e-12)


def test_readout_scales_and_offsets_the_reported_state():
    raw = raw_of(SYSTEM1)
    raw["detector"]["readout"] = {"scale": [1.0, 1.0, 0.5, 2.0], "offset": [0.0, 0.0, 0.01, -0.02]}
    plain, scaled = make_beamline(raw_of(SYSTEM1)), make_beamline(raw)
    a, _ = plain.state(np.zeros((1, 12)))
    b, _ = scaled.state(np.zeros((1, 12)))
    assert np.allclose(b, a * [1, 1, 0.5, 2.0] + [0, 0, 0.01, -0.02], atol=1e-15)


@pytest.mark.parametrize(
    "change, field",
    [
        (lambda r: r["elements"][0].update(motion={"matrix": np.eye(6).tolist()}), "motion"),  # fold is fixed
        (lambda r: r["elements"][1].update(motion={"matrix": np.eye(5).tolist()}), "motion.matrix"),
        (lambda r: r["elements"][1].update(motion={"matrix": [[float("nan")] * 6] * 6}), "motion.matrix"),
        (lambda r: r["detector"].update(readout={"scale": [1, 1, 0, 1]}), "readout.scale"),
    ],
)
def test_bad_motion_or_readout_is_named(change, field):
    raw = raw_of(SYSTEM1)
    change(raw)
    with pytest.raises(BeamlineError, match=field.split(".")[0]):
        parse_beamline(raw, "bad.yaml")


def test_model_at_zero_is_the_tracer_and_its_jacobian_is_the_finite_difference():
    beamline = committed("system2")
    model = CalibrationModel(beamline, n_rays=128)
    dofs = torch.as_tensor(np.random.default_rng(1).uniform(*beamline.dof_bounds, (6, 30)))
    states, valid = model.states(model.zeros(), dofs)
    expected, _ = beamline.state(dofs.numpy(), n_rays=128)
    assert np.allclose(states.numpy(), expected, atol=1e-12)
    theta = torch.as_tensor(np.random.default_rng(2).normal(0, 0.2, model.size))
    _, _, jac = jacobian(model, theta, dofs)
    for i in np.random.default_rng(3).choice(model.size, 12, replace=False):
        step = torch.zeros(model.size, dtype=torch.float64)
        step[i] = 1e-6
        fd = (model.states(theta + step, dofs)[0] - model.states(theta - step, dofs)[0]) / 2e-6
        assert torch.allclose(jac[:, :, i], fd, atol=1e-6), model.names[i]


def truth_model(path, changes: dict, n_rays: int, only=None):
    """The calibration model of ``path`` (fitting ``only`` those numbers, if given) and the theta that
    makes its numbers ``changes``."""
    raw = raw_of(path)
    raw["rays"] = n_rays
    model = CalibrationModel(make_beamline(raw), n_rays=n_rays, only=only)
    theta = np.zeros(model.size)
    drawing = model.physical(theta)
    for name, value in changes.items():
        p = model.parameters[model.names.index(name)]
        theta[model.names.index(name)] = (
            np.log(value / drawing[name][0]) if p.log else value - drawing[name][0]
        ) / p.sigma
    return model, torch.as_tensor(theta)


def perturbed_samples(path, changes: dict, n: int, seed: int, n_rays: int):
    """Samples of a twin whose numbers ``changes`` (parameter name -> physical value) differ from the file,
    traced with ``n_rays`` rays, and the file's beamline set to trace with as many (so that the
    ray-sampling floor of the comparison is rounding)."""
    model, theta = truth_model(path, changes, n_rays)
    beamline = model.beamline
    dofs = np.random.default_rng(seed).uniform(*beamline.dof_bounds, (n, len(beamline.dofs)))
    with torch.no_grad():
        states, valid = model.states(theta, torch.as_tensor(dofs))
    return beamline, Dataset("<truth>", "0" * 64, "offsets", dofs, states.numpy(), valid.numpy())


SYSTEM1_ERRORS = {
    "pose.m1.tilt_x": 0.03,  # deg
    "pose.m2.x": -18.485466 + 0.3,  # mm
    "surface.m2.radius": 203.0,  # mm
    "motion.m1[y,x]": 0.15,  # the x stage also moves the mirror along y
    "motion.m2[x,x]": 0.9,  # the x stage moves 10 % less than it says
    "motion.m2[x,tilt_y]": 2.0,  # turning m2 also shifts it (a pivot 115 mm off the vertex)
    "readout.scale.a": 1.1,
}


def test_calibration_recovers_known_errors_of_system1():
    beamline, data = perturbed_samples(SYSTEM1, SYSTEM1_ERRORS, 200, seed=4, n_rays=128)
    groups = ("poses", "surfaces", "motion", "readout")
    settings = FitSettings(restarts=0, iterations=30, prior_weight=0.01)  # exact data: a weaker prior
    result = calibrate(
        beamline, data, groups=groups, holdout=0.25, seed=0, n_rays=128, settings=settings, show_progress=False
    )
    held = result.report["held_out"]
    drawing = result.report["drawing_held_out"]
    assert drawing["wmae_mean"] > 0.1  # the errors matter ...
    assert held["wmae_mean"] < 5e-4  # ... and the calibrated twin predicts samples it never saw
    # what the data determines is how each motor moves the spot: the calibrated twin's sensitivities
    # (d state / d DOF) must be the perturbed twin's, though single numbers may trade off against others
    truth = truth_model(SYSTEM1, SYSTEM1_ERRORS, n_rays=128)
    at = torch.zeros(3, 12, dtype=torch.float64)
    expected = torch.autograd.functional.jacobian(lambda q: truth[0].states(truth[1], q)[0].sum(0), at).sum(1)
    found = torch.autograd.functional.jacobian(lambda q: result.beamline.state(q, n_rays=128)[0].sum(0), at).sum(1)
    assert torch.allclose(found / 3, expected / 3, atol=0.02 * float(expected.abs().max() / 3))
    physical = result.model.physical(result.fit.theta)
    assert physical["motion.m2[x,tilt_y]"][1] == pytest.approx(2.0, rel=0.1)  # the pivot offset, well determined
    assert physical["motion.m2[x,x]"][1] == pytest.approx(0.9, rel=0.02)


def test_calibration_recovers_known_errors_of_system2():
    """The focusing cylinder's radius, the source's pointing and a motor's scale, with every surface,
    source and motion number of the 30-DOF beamline free (190 of them). With its 30 pose numbers free
    too, 150 samples do not suffice: the fit settles where other poses compensate (docs/calibration.md)."""
    errors = {"surface.m5.radius": 300.0, "source.direction.e1": 0.05, "motion.m5[y,y]": 0.9}
    beamline, data = perturbed_samples(SYSTEM2, errors, 200, seed=5, n_rays=128)
    settings = FitSettings(restarts=0, iterations=40, prior_weight=0.01)
    result = calibrate(
        beamline,
        data,
        groups=("surfaces", "source", "motion"),
        holdout=0.25,
        seed=0,
        n_rays=128,
        settings=settings,
        show_progress=False,
    )
    assert result.report["drawing_held_out"]["wmae_mean"] > 0.1
    assert result.report["held_out"]["wmae_mean"] < 0.01
    radius = result.model.physical(result.fit.theta)["surface.m5.radius"][1]
    assert radius == pytest.approx(300.0, rel=0.005)


def test_cli_writes_a_valid_calibrated_file_that_traces_and_reports(tmp_path):
    beamline, data = perturbed_samples(SYSTEM1, {"pose.m2.x": -18.2}, 80, seed=6, n_rays=64)
    path = tmp_path / "samples.npz"
    np.savez(path, params=data.dofs, state=data.states)
    out = tmp_path / "cal.yaml"
    args = ["fit", str(SYSTEM1), "--data", str(path), "--out", str(out), "--fit", "poses,motion", "--rays", "64"]
    assert calibrate_main(args + ["--iterations", "4", "--restarts", "1", "--max-samples", "50"]) == 0
    calibrated = optics_twin.load(out)
    assert calibrated.spec.calibration["data"]["sha256"] != "0" * 64
    split = calibrated.spec.calibration["split"]
    assert split["train_samples"] == 50 and split["fitted_samples"] <= 50  # only samples with a spot are fitted
    states, valid = calibrated.state(np.zeros((1, 12)))
    assert valid.all() and np.isfinite(states).all()
    assert calibrate_main(["report", str(out), "--data", str(path)]) == 0


def test_a_batch_of_rows_is_fitted_and_judged_alone_and_the_file_says_which(tmp_path):
    """``fit --rows 40:120``: training and held-out rows all inside the batch, recorded in the file's split, so
    that everything reading the split (report, lost-threshold, the transfer protocol) uses the same rows."""
    from optics_twin.calibrate import read_dataset, training_rows
    from optics_twin.calibrate.data import split

    beamline, data = perturbed_samples(SYSTEM1, {"pose.m2.x": -18.2}, 160, seed=7, n_rays=64)
    path = tmp_path / "samples.npz"
    np.savez(path, params=data.dofs, state=data.states)
    out = tmp_path / "cal.yaml"
    args = ["fit", str(SYSTEM1), "--data", str(path), "--out", str(out), "--fit", "poses", "--rays", "64"]
    assert calibrate_main(args + ["--iterations", "2", "--restarts", "0", "--rows", "40:120"]) == 0
    calibrated = optics_twin.load(out)
    assert calibrated.spec.calibration["split"]["rows"] == [40, 120]
    train, held = training_rows(calibrated, read_dataset(path, calibrated))
    assert len(train) + len(held) == 80 and set(train) | set(held) == set(range(40, 120))
    assert len(held) == 8 and calibrated.spec.calibration["split"]["held_out_samples"] == 8
    # the same rows as the batch split on its own, shifted: a report on the batch alone scores the same samples
    sub_train, sub_held = split(80, 0.1, 0)
    assert (held == 40 + sub_held).all() and (train == 40 + sub_train).all()
    assert calibrate_main(["report", str(out), "--data", str(path)]) == 0
    with pytest.raises(SystemExit):
        calibrate_main(args + ["--rows", "120:40"])


@pytest.mark.parametrize(
    "argv, says",
    [
        (["report", str(SYSTEM1), "--data", "d.npz", "--rays", "64"], "unrecognized arguments: --rays"),
        (["size-readout", str(SYSTEM1), "--data", "d.npz", "--out", "n.yaml", "--holdout", "0.2"], "--holdout"),
        (["fit", str(SYSTEM1), "--data", "d.npz"], "--out"),
        ([str(SYSTEM1), "--data", "d.npz"], "--out"),  # no subcommand named: fit
        (["fit", str(SYSTEM1), "--data", "d.npz", "--out", "c.yaml", "--rays", "8"], "--rays"),
    ],
)
def test_each_subcommand_takes_only_its_own_options(argv, says, capsys):
    with pytest.raises(SystemExit) as refused:
        calibrate_main(argv)
    err = capsys.readouterr().err
    assert refused.value.code == 2 and says in err and len(err.strip().splitlines()) == 1


def test_the_command_a_calibrated_file_records_runs_again(tmp_path):
    """Calibrated files record ``python -m optics_twin.calibrate [fit] BEAMLINE ...`` (older ones leave the
    default subcommand unnamed): it still parses as a fit (written elsewhere: the shipped file itself is
    never overwritten)."""
    import shlex

    from optics_twin.calibrate.__main__ import COMMANDS, build_parser

    commands = [
        optics_twin.load(p).spec.calibration["command"] for p in (REPO / "beamlines").glob("*_calibrated*.yaml")
    ]
    recorded = [c for c in commands if c.startswith("python -m optics_twin.calibrate ")]
    assert len(recorded) >= 2  # system1_calibrated.yaml, system2_calibrated.yaml
    for command in recorded:
        argv = shlex.split(command)[3:]  # after python -m optics_twin.calibrate
        if argv[0] == "fit":
            argv = argv[1:]
        assert argv[0] not in COMMANDS, command
        argv[argv.index("--out") + 1] = str(tmp_path / "again.yaml")
        args = build_parser().parse_args(["fit", *argv])
        assert args.command == "fit" and args.beamline.endswith(".yaml") and args.run.__name__ == "_fit"


@pytest.mark.parametrize("problem", ["other beamline", "nan rows", "too few", "missing folder"])
def test_bad_calibration_input_exits_2_with_a_message(tmp_path, capsys, problem, reference_dir):
    data = tmp_path / "d.npz"
    rng = np.random.default_rng(0)
    params, states = rng.uniform(-0.4, 0.4, (40, 12)), np.tile([0.0, 0.0, 0.1, 0.1], (40, 1))
    out = str(tmp_path / "cal.yaml")
    if problem == "other beamline":
        data = reference_dir / "system2_zemax.npz"
    elif problem == "nan rows":
        params[3, 2] = np.nan
    elif problem == "too few":
        params, states = params[:5], states[:5]
    else:  # an output folder that cannot be made (missing ones are made): refused by the parser, before work
        (tmp_path / "a_file").write_text("")
        out = str(tmp_path / "a_file" / "cal.yaml")
    if problem != "other beamline":
        np.savez(data, params=params, state=states)
    try:
        code = calibrate_main([str(SYSTEM1), "--data", str(data), "--out", out])
    except SystemExit as refused:
        code = refused.code
    assert code == 2
    err = capsys.readouterr().err
    assert "error: " in err.splitlines()[0] and "Traceback" not in err
    assert {"other beamline": "params", "nan rows": "NaN", "too few": "at least", "missing folder": "folder"}[
        problem
    ] in err


def test_auto_convention_reads_system2_as_absolute(reference_dir):
    data = read_dataset(reference_dir / "system2_zemax.npz", committed("system2"))
    assert data.convention == "absolute" and np.abs(np.median(data.dofs, 0)).max() < 0.5


def test_calibration_recovers_a_kb_misalignment_and_bender_errors_from_50_measurements():
    """Pitch and height errors of both KB mirrors (10 and 9 urad, 20 and 30 um) and both benders' image
    distances (+-1 %), from 50 readings (40 fitted, 10 held out) of the exact camera at random DOF
    settings within half their ranges: each error recovered to 1 % of itself."""
    raw = raw_of(KB)
    nominal = make_beamline(raw).nominal_poses
    errors = {
        "pose.m1.tilt_x": nominal[1, 3] + 0.0006,  # deg: m1's pitch (about its sagittal axis, global x)
        "pose.m2.tilt_y": nominal[2, 4] - 0.0005,  # deg: m2's pitch (its sagittal axis is vertical)
        "pose.m1.y": nominal[1, 1] + 0.02,  # mm: m1's height (along its normal)
        "pose.m2.x": nominal[2, 0] - 0.03,  # mm: m2's (horizontal) height
        "surface.m1.q": 1212.0,  # mm: the benders' image distances, 1 % off
        "surface.m2.q": 792.0,
    }
    model, theta = truth_model(KB, errors, 1024, only=tuple(errors))
    beamline = model.beamline
    low, high = beamline.dof_bounds
    dofs = np.random.default_rng(3).uniform(low / 2, high / 2, (50, len(low)))
    with torch.no_grad():
        states, valid = model.states(theta, torch.as_tensor(dofs))
    data = Dataset("<truth>", "0" * 64, "offsets", dofs, states.numpy(), valid.numpy())
    result = calibrate(
        beamline,
        data,
        groups=("poses", "surfaces"),
        only=tuple(errors),
        holdout=0.2,
        n_rays=1024,
        settings=FitSettings(restarts=0, iterations=80, prior_weight=0.001),
        show_progress=False,
        size_readout=False,
    )
    assert len(result.train) == 40
    fitted = result.model.physical(result.fit.theta)
    for name, truth in errors.items():
        start, value, _ = fitted[name]
        assert abs(value - truth) <= 0.01 * abs(truth - start), name
    assert result.report["held_out"]["wmae_mean"] < 1e-5  # mm: the fitted twin predicts unseen readings
    written = result.beamline  # an ordinary beamline file, with its fitted poses written out
    again, _ = written.state(dofs[:5])
    assert np.abs(again - states.numpy()[:5]).max() < 1e-5


def test_system1_laid_out_from_its_levers_predicts_the_held_out_samples(reference_dir):
    # beamlines/system1_levers.yaml: the layout the first-order levers give, no motion matrix, no size
    # slopes; on the samples its fit held out, the chief ray meets the data's centres within 2 um
    from optics_twin.beamline import load
    from optics_twin.calibrate.data import split

    data = np.load(reference_dir / "system1_zemax.npz")
    params, state = data["params"], data["state"]
    _, held = split(len(params), 0.1, 0)
    twin = load(REPO / "beamlines" / "system1_levers.yaml")
    assert not twin.readout_slopes.any() and all((m == np.eye(6)).all() for m in twin.motion)
    model, valid = twin.state(params[held])
    seen = valid & (state[held, 2] > 0)
    error = np.abs(model[seen] - state[held][seen])
    assert seen.sum() >= 280
    assert error[:, :2].mean() < 0.002 and np.median(error[:, :2]) < 1e-4
    assert (error[:, :2].mean(1) + error[:, 2] + error[:, 3]).mean() < 0.008


def test_the_transfer_levers_twin_was_fitted_on_the_calibration_part_only(reference_dir):
    # beamlines/system1_levers_300.yaml names, and hashes, exactly rl.transfer's calibration part: the
    # machine part its agents and aligners are judged on was never fitted
    from optics_twin.beamline import load
    from rl.transfer.protocol import Paths, split_parts

    _, calibration_part, _ = split_parts(Paths("system1", 300))
    twin = load(REPO / "beamlines" / "system1_levers_300.yaml")
    block = twin.spec.calibration
    assert block["data"]["sha256"] == calibration_part.sha256
    assert block["split"]["train_samples"] == 300 and block["split"]["holdout"] == 0.0


def test_size_readout_refits_a_file_whose_calibration_block_another_tool_wrote(reference_dir, tmp_path):
    # benchmarks.levers_layout writes data and split only: the refit and its header work from what is there
    from optics_twin.calibrate.__main__ import main

    out = tmp_path / "slopes.yaml"
    data = reference_dir / "system1_zemax.npz"
    assert (
        main(["size-readout", str(REPO / "beamlines" / "system1_levers.yaml"), "--data", str(data), "--out", str(out)])
        == 0
    )
    text = out.read_text()
    assert "dof_slopes" in text and "Held-out (285 samples)" in text
