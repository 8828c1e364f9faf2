"""The alignment plan on standard devices: plain ophyd.sim motors in urad and um with absolute zeros, a plain
ophyd detector with named fields, an image signal fitted by the project's spot fit, a dry run through
bluesky's summarize_plan, JSON documents with hinted motors, and the auto-exposure step."""

import contextlib
import dataclasses
import io
import json
import math

import numpy as np
import pytest
import yaml
from bluesky import RunEngine
from bluesky.simulators import summarize_plan
from ophyd import Component, Device, Kind, Signal
from ophyd.sim import SynAxis
from ophyd.status import DeviceStatus

import optics_twin
from optics_twin.camera import CameraModel
from optics_twin.devices import SimulatedBeamline
from optics_twin.errors import UsageError
from rl.aligners import make_aligner
from rl.hardware import AutoExposure, Axis, FieldSpot, ImageSpot, axes_for
from rl.plans import align
from tests.conftest import REPO, SYSTEM1, committed

SYSTEM2_CALIBRATED = REPO / "beamlines" / "system2_calibrated.yaml"


class StatsCamera(Device):
    """A plain ophyd detector, no project code: an areaDetector-Stats-like reading in um (1-sigma widths).

    Its trigger asks a "machine" (here the calibrated twin, standing in for the optics) for the spot where
    the motors stand, converting the motors' absolute urad / um readings back with its own arithmetic."""

    centroid_x = Component(Signal, value=0.0, kind=Kind.hinted)
    centroid_y = Component(Signal, value=0.0, kind=Kind.hinted)
    sigma_x = Component(Signal, value=0.0, kind=Kind.hinted)
    sigma_y = Component(Signal, value=0.0, kind=Kind.hinted)
    total = Component(Signal, value=0.0, kind=Kind.normal)

    def __init__(self, *args, machine, motors, zeros, **kwargs):
        super().__init__(*args, **kwargs)
        self.machine, self.motors, self.zeros = machine, motors, zeros

    def offsets(self):
        out = []
        for dof in self.machine.dofs:
            position = self.motors[dof.name].readback.get()
            if dof.unit == "deg":
                out.append(math.degrees(position * 1e-6) - self.zeros[dof.name])
            else:
                out.append(position / 1000.0 - self.zeros[dof.name])
        return np.array(out)

    def trigger(self):
        state, valid = self.machine.state(self.offsets()[None])
        state = np.asarray(state[0], float)
        seen = bool(valid[0])
        for signal, value in zip(
            (self.centroid_x, self.centroid_y, self.sigma_x, self.sigma_y), state * [1e3, 1e3, 500, 500], strict=True
        ):
            signal.put(float(value) if seen else float("nan"))
        self.total.put(1.0 if seen else 0.0)
        status = DeviceStatus(self)
        status.set_finished()
        return status


def plain_beamline(beamline, start):
    """SynAxis motors (urad for tilts, um for lengths) reading absolute positions; the calibrated file's
    motor_zero, read from the YAML itself, is where each reads the drawing's nominal."""
    zeros = yaml.safe_load(SYSTEM2_CALIBRATED.read_text())["calibration"]["motor_zero"]
    motors = {}
    for dof, offset in zip(beamline.dofs, start, strict=True):
        absolute = zeros[dof.name] + offset
        value = math.radians(absolute) * 1e6 if dof.unit == "deg" else absolute * 1000.0
        motors[dof.name] = SynAxis(name=dof.name.replace(".", "_"), value=value, delay=0)
    camera = StatsCamera(name="cam", machine=beamline, motors=motors, zeros=zeros)
    return motors, camera, zeros


def test_the_plan_aligns_plain_ophyd_devices_in_urad_and_um_with_absolute_zeros():
    beamline = optics_twin.load(SYSTEM2_CALIBRATED)
    rng = np.random.default_rng(4)
    start = rng.uniform(*beamline.dof_bounds) * 0.05
    target_dofs = rng.uniform(*beamline.dof_bounds) * 0.05
    target = np.asarray(beamline.state(target_dofs[None])[0][0], float)
    motors, camera, zeros = plain_beamline(beamline, start)
    units = {d.name: "urad" if d.unit == "deg" else "um" for d in beamline.dofs}
    axes = axes_for(beamline, motors, units, absolute=True)
    spot = FieldSpot(
        camera, {"cx": "centroid_x", "cy": "centroid_y", "a": "sigma_x", "b": "sigma_y"}, unit="um", widths="sigma"
    )
    engine = RunEngine({}, call_returns_result=True)
    documents = []
    engine.subscribe(lambda name, doc: documents.append((name, doc)))
    aligner = make_aligner("gradient", beamline)
    result = engine(align(aligner, axes, spot, target, 0.05, 10, beamline=beamline)).plan_result
    assert result["success"], result
    assert result["steps"] <= 4
    # the motors ended where the machine's spot is the target, read back through the test's own arithmetic
    final = np.asarray(beamline.state(camera.offsets()[None])[0][0], float)
    assert np.abs(final - target).sum() <= 0.1
    for _, doc in documents:  # every document is JSON
        json.dumps(doc)
    start_doc = next(d for n, d in documents if n == "start")
    assert start_doc["motor_units"][3] == "urad" and start_doc["motor_zeros"][9] == pytest.approx(-349065.85, abs=0.01)
    assert start_doc["motor_zeros"][7] == pytest.approx(15000.0)  # m2.y, 15 mm
    descriptor = next(d for n, d in documents if n == "descriptor")
    hinted = {f for obj in descriptor["hints"].values() for f in obj.get("fields", [])}
    assert {"m1_x", "m4_tilt_x", "cam_centroid_x", "aligner_wmae"} <= hinted


def test_axis_units_zeros_and_signs():
    beamline = committed("system1")
    tilt, shift = beamline.dofs[3], beamline.dofs[0]
    assert tilt.unit == "deg" and shift.unit == "mm"
    axis = Axis(None, "mrad", zero=5.0, sign=-1)
    assert axis.to_device(tilt, 0.1) == pytest.approx(5.0 - math.radians(0.1) * 1e3)
    assert axis.to_offset(tilt, axis.to_device(tilt, 0.1)) == pytest.approx(0.1)
    assert Axis(None, "um").to_device(shift, 0.25) == pytest.approx(250.0)
    with pytest.raises(UsageError, match="not a unit of angle"):
        Axis(None, "um").factor(tilt)
    with pytest.raises(UsageError, match="missing"):
        axes_for(beamline, {d.name: None for d in beamline.dofs[:-1]} | {"extra": None})


def test_a_reading_without_the_named_field_says_which():
    beamline = optics_twin.load(SYSTEM2_CALIBRATED)
    motors, camera, _ = plain_beamline(beamline, np.zeros(len(beamline.dofs)))
    engine = RunEngine({}, call_returns_result=True)
    with pytest.raises(UsageError, match="no field 'cx'"):  # the default fields, on a Stats-like camera
        engine(
            align(
                make_aligner("gradient", beamline),
                axes_for(beamline, motors),
                camera,
                [0, 0, 0.1, 0.1],
                beamline=beamline,
            )
        )


def test_the_spot_from_an_image_signal_is_the_cameras_own_fit():
    sim = SimulatedBeamline.from_yaml(SYSTEM1, seed=2)
    sim.camera.trigger()
    spot = ImageSpot(sim.camera, sim.camera.image, sim.camera.grid, min_signal=1e4)
    reading = spot.parse(sim.camera.image.get().ravel())  # flat, as an areaDetector's array_data
    assert reading.beam and not reading.saturated and 0.05 < reading.peak < 0.95
    assert reading.state == pytest.approx(sim.camera.state()[0], abs=1e-12)
    result = RunEngine({}, call_returns_result=True)(
        align(
            make_aligner("gradient", sim.beamline),
            sim.motors,
            spot,
            [0.3, -0.2, 0.12, 0.1],
            0.05,
            6,
            beamline=sim.beamline,
        )
    ).plan_result
    assert result["success"], result


def test_summarize_plan_shows_the_moves_of_a_dry_run():
    beamline = committed("system1")
    sim = SimulatedBeamline(beamline)
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        summarize_plan(
            align(make_aligner("gradient", beamline), sim.motors, sim.camera, [0.3, -0.2, 0.12, 0.1], 0.05, 5)
        )
    moves = [line for line in printed.getvalue().splitlines() if "->" in line]
    assert len(moves) >= len(beamline.dofs)  # at least one move of every motor
    assert {line.split("->")[0].strip() for line in moves} >= {"m1_x", "m2_tilt_z"}
    assert all(m.position == 0.0 for m in sim.motors.values())  # nothing moved


def test_auto_exposure_brings_a_saturated_camera_back_into_range_and_the_plan_aligns():
    bright = dataclasses.replace(CameraModel.default(), exposure_ms=2000.0)  # 200 x the default light
    sim = SimulatedBeamline.from_yaml(SYSTEM1, camera=bright, seed=0)
    engine = RunEngine({}, call_returns_result=True)
    documents = []
    engine.subscribe(lambda name, doc: documents.append((name, doc)))
    control = AutoExposure(sim.camera.exposure_ms, low=0.1, high=2000.0)
    aligner = make_aligner("gradient", sim.beamline)
    result = engine(
        align(aligner, sim.motors, sim.camera, [0.3, -0.2, 0.12, 0.1], 0.05, 6, exposure=control)
    ).plan_result
    assert result["success"], result
    first = next(d["data"] for n, d in documents if n == "event")
    assert "exposure 2000 -> 15.625 ms (saturated, 7 changes)" in first["aligner_message"]
    assert first["camera_saturated"] == 0 and 0.05 <= first["camera_peak"] < 1.0
    assert sim.camera.exposure_ms.get() == 15.625
    # a dim frame is brought up: 0.05 ms gives a peak under 5 % of full scale
    dim = SimulatedBeamline.from_yaml(SYSTEM1, camera=dataclasses.replace(CameraModel.default(), exposure_ms=0.05))
    result = align_to_the_test_target(dim, AutoExposure(dim.camera.exposure_ms, low=0.01, high=100.0))
    assert result["success"] and dim.camera.exposure_ms.get() > 0.05


def test_without_room_to_lower_the_exposure_a_saturated_frame_still_stops_the_plan():
    bright = dataclasses.replace(CameraModel.default(), exposure_ms=2000.0)
    sim = SimulatedBeamline.from_yaml(SYSTEM1, camera=bright, seed=0)
    result = align_to_the_test_target(sim, AutoExposure(sim.camera.exposure_ms, low=1000.0, high=2000.0))
    assert not result["success"] and "saturated" in result["message"]


def align_to_the_test_target(sim, control):
    """The model-based aligner on the twin's devices with an exposure control, towards a reachable target."""
    aligner = make_aligner("gradient", sim.beamline)
    plan = align(aligner, sim.motors, sim.camera, [0.3, -0.2, 0.12, 0.1], 0.05, 6, exposure=control)
    return RunEngine({}, call_returns_result=True)(plan).plan_result


def test_the_demo_dry_run_prints_the_moves_and_moves_nothing(capsys):
    from rl.bluesky_demo import main

    assert main([str(SYSTEM1), "--method", "gradient", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "Open Run" in out and sum("->" in line for line in out.splitlines()) >= 12
