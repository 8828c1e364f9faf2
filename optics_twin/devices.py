"""The twin as a beamline to Bluesky: ophyd motors for its DOFs and a camera that images its spot.

    from bluesky import RunEngine
    from optics_twin.devices import SimulatedBeamline
    sim = SimulatedBeamline.from_yaml("beamlines/system1.yaml")
    RE = RunEngine()
    RE(bluesky.plans.count([sim.camera, *sim.motors.values()]))

Why ophyd (the classic, synchronous library) rather than ophyd-async: the aligners here decide one
move at a time from the last reading, which is what ophyd's ``set()``/``trigger()`` statuses and
Bluesky's plan stubs express directly; blop's agents take ophyd-style readables and movables; and a
facility's EPICS motors and area detectors have mature ophyd classes (``EpicsMotor``,
``AreaDetector``) to swap in (docs/beamline-use.md).

* :class:`TwinMotor`: one adjustable DOF as a positioner (mm or degrees from nominal), with its soft
  limits from the DOF's range, a settle time, optional backlash (a reversal loses ``backlash`` of
  travel: the optic lags the command by half of it against the direction of the last move) and
  optional readback noise (the encoder's reading jitters; the optic does not).
* :class:`TwinCamera`: on ``trigger()`` it traces the optics where the motors really put them (with
  :data:`~optics_twin.camera.IMAGE_RAYS` rays, so that the frame looks like a camera's), renders
  the hits on the detector's pixel grid with a :class:`~optics_twin.camera.CameraModel` and fits the
  spot (:func:`~optics_twin.camera.fit_spot`); it reads ``cx``, ``cy``, ``a``, ``b`` (mm), ``beam``
  (1 or 0), the flux (the fraction of launched rays on the sensor: what slits trade), the signal,
  whether it saturated or was clipped, and (not in event documents: 10^6 pixels)
  the last image.

Units: motors in the DOF's unit (mm for x, y, z, degrees for tilts); the camera's state in mm.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import torch

try:
    from ophyd import Component, Device, Kind, Signal
    from ophyd.positioner import SoftPositioner
    from ophyd.status import DeviceStatus
except ImportError as missing:  # the facility stack is an extra
    from optics_twin.extras import require

    require("bluesky", "optics_twin.devices")
    raise missing

from optics_twin.beamline import Beamline, load
from optics_twin.camera import FULL_SCALE, IMAGE_RAYS, CameraModel, Grid, fit_spot, render


class TwinMotor(SoftPositioner):
    """A simulated motor for one DOF; see the module docstring. Position: offset from nominal (mm, deg)."""

    def __init__(
        self,
        name: str,
        dof,
        *,
        backlash: float = 0.0,
        readback_noise: float = 0.0,
        settle_time: float = 0.0,
        rng: np.random.Generator | None = None,
    ):
        self.dof, self.backlash, self.readback_noise = dof, float(backlash), float(readback_noise)
        self.rng = rng or np.random.default_rng()
        self.true_position = 0.0
        self._direction = 0.0
        super().__init__(name=name, egu=dof.unit, limits=(dof.low, dof.high), init_pos=0.0, settle_time=settle_time)

    def _setup_move(self, position, status):
        step = float(position) - self.true_position - self._direction * self.backlash / 2
        if abs(step) > 0:
            self._direction = float(np.sign(step))
        self.true_position = float(position) - self._direction * self.backlash / 2
        self._commanded = float(position)
        super()._setup_move(position, status)

    @property
    def hints(self):
        """The position is hinted: Bluesky's live table and plots show it."""
        return {"fields": [self.name]}

    def _set_position(self, value, **kwargs):
        noise = self.readback_noise * self.rng.standard_normal() if self.readback_noise else 0.0
        super()._set_position(float(value) + noise, **kwargs)


class TwinCamera(Device):
    """A simulated camera looking at the twin's detector; see the module docstring."""

    cx = Component(Signal, value=0.0, kind=Kind.hinted)
    cy = Component(Signal, value=0.0, kind=Kind.hinted)
    a = Component(Signal, value=0.0, kind=Kind.hinted)
    b = Component(Signal, value=0.0, kind=Kind.hinted)
    beam = Component(Signal, value=0, kind=Kind.normal)
    flux = Component(Signal, value=0.0, kind=Kind.normal)  # the fraction of launched rays on the sensor
    signal = Component(Signal, value=0.0, kind=Kind.normal)
    saturated = Component(Signal, value=0, kind=Kind.normal)
    peak = Component(Signal, value=0.0, kind=Kind.normal)  # brightest pixel above background / full scale
    clipped = Component(Signal, value=0, kind=Kind.normal)
    image = Component(Signal, value=np.zeros((1, 1)), kind=Kind.omitted)
    exposure_ms = Component(Signal, value=10.0, kind=Kind.config)  # settable: the next trigger uses it

    def __init__(
        self,
        *args,
        beamline: Beamline,
        motors: dict,
        model: CameraModel,
        rng=None,
        exact=False,
        image_rays: int = IMAGE_RAYS,
        **kwargs,
    ):
        super().__init__(*args, **kwargs)
        self.beamline, self.motors, self.model = beamline, motors, model
        self.image_rays = int(image_rays)  # rays traced for a rendered frame (the exact reading: the file's)
        self.rng = rng or np.random.default_rng()
        self.exact = exact  # report the ray-hit state itself (no image): the twin's own reading
        nx, ny = beamline.spec.detector.pixels or (1000, 1000)
        self.grid = Grid(beamline.detector.width, beamline.detector.height, nx, ny)
        self.exposure_ms.put(model.exposure_ms)

    def dofs(self) -> np.ndarray:
        """Where the motors really put the optics: DOF offsets (mm, degrees) in the beamline's order."""
        return np.array([self.motors[name].true_position for name in self.beamline.dof_names])

    def trigger(self):
        status = DeviceStatus(self)
        with torch.no_grad():
            spot = self.beamline.spot(self.dofs()[None], n_rays=None if self.exact else self.image_rays)
        if self.exact:
            state, beam = spot.stats.state[0].numpy(), bool(spot.stats.valid[0])
            signal, saturated, clipped, peak = float(spot.stats.arrived[0]), False, False, float("nan")
        else:
            model = replace(self.model, exposure_ms=float(self.exposure_ms.get()))
            arrived = spot.result.arrived[0].numpy()
            u, v = spot.result.u[0].numpy()[arrived], spot.result.v[0].numpy()[arrived]
            frame = render(u, v, self.grid, model, self.rng, launched=spot.launched)
            fraction = self.beamline.spec.detector.min_arrived_fraction  # the twin's own "beam lost" rule
            fit = fit_spot(frame, self.grid, min_signal=fraction * model.full_signal(), saturation=model.saturation)
            state, beam, signal, saturated, clipped = fit.state, fit.beam, fit.signal, fit.saturated, fit.clipped
            peak = fit.peak if model.saturation <= FULL_SCALE else float("nan")  # an ideal camera has no full scale
            self.image.put(frame)
        for name, value in zip(("cx", "cy", "a", "b"), state, strict=True):
            getattr(self, name).put(float(value) if beam else 0.0)
        self.beam.put(int(beam))
        self.flux.put(float(spot.stats.arrived[0]) / spot.launched)
        self.signal.put(float(signal))
        self.saturated.put(int(saturated))
        self.clipped.put(int(clipped))
        self.peak.put(peak)
        status.set_finished()
        return status

    def state(self) -> tuple[np.ndarray, bool]:
        """The last reading: ``[cx, cy, a, b]`` (mm) and whether there was a beam."""
        return np.array([getattr(self, n).get() for n in ("cx", "cy", "a", "b")]), bool(self.beam.get())


class SimulatedBeamline:
    """A beamline YAML made into ophyd devices: ``motors`` (DOF name -> :class:`TwinMotor`) and ``camera``."""

    def __init__(
        self,
        beamline: Beamline,
        camera: CameraModel | None = None,
        *,
        backlash: float = 0.0,
        readback_noise: float = 0.0,
        settle_time: float = 0.0,
        seed: int = 0,
        exact: bool = False,
    ):
        self.beamline = beamline
        rng = np.random.default_rng(seed)
        self.motors = {
            d.name: TwinMotor(
                d.name.replace(".", "_"),
                d,
                backlash=backlash,
                readback_noise=readback_noise,
                settle_time=settle_time,
                rng=rng,
            )
            for d in beamline.dofs
        }
        self.camera = TwinCamera(
            name="camera",
            beamline=beamline,
            motors=self.motors,
            model=camera or CameraModel.default(),
            rng=rng,
            exact=exact,
        )

    @classmethod
    def from_yaml(cls, path, **kwargs) -> SimulatedBeamline:
        return cls(load(path), **kwargs)

    def move_to(self, dofs: np.ndarray) -> None:
        """Put every motor at ``dofs`` at once (outside a plan: setting up a test or a start)."""
        for name, value in zip(self.beamline.dof_names, dofs, strict=True):
            self.motors[name].set(float(value)).wait(timeout=5)
        time.sleep(0)
