"""Alignment as a Bluesky plan: any aligner (a trained agent, the model-based one) driving motors and a camera.

    from bluesky import RunEngine
    from optics_twin.devices import SimulatedBeamline
    from rl.plans import align
    RE = RunEngine()
    RE(align(aligner, sim.motors, sim.camera, target=[0.1, -0.2, 0.12, 0.1], epsilon=0.05, max_steps=10))

The plan reads the camera, asks the aligner for the next move, keeps it inside the motors' soft limits
and a per-step travel cap, moves (the motors settle), reads again, and stops when the WMAE to the
target is within epsilon (and the tolerance, if given) or the steps are spent. When the camera sees no
beam it moves back to the last position where it did and stops, with a message; a saturated frame is
never trusted (with ``exposure=AutoExposure(...)`` the plan first halves the exposure until it is not).

Every device is reached through Bluesky messages (``trigger``, ``read``, ``rd``, ``set``), so the
devices are any ophyd or ophyd-async ones that meet :mod:`rl.hardware`'s contract (axes with units and
zeros, a spot from named fields or an image); the twin's (:mod:`optics_twin.devices`) are one
implementation. Every reading is one event of one run with the motor positions (hinted, so the live
table shows them), the camera's spot, and an ``aligner`` device holding the step, the target, the WMAE,
the attention weights (for the attention actor) and a message; every document is JSON. The start
document says which aligner, target, epsilon, limits, motors, units and zeros were used.

Dry run: ``bluesky.simulators.summarize_plan(align(..., beamline=model))`` answers no message, so the
plan reads the model's spot at the commanded positions instead (from the nominal) and the summary
lists every move the aligner would make on the model (``python -m rl.bluesky_demo ... --dry-run``).
"""

from __future__ import annotations

import numpy as np

try:
    from bluesky import plan_stubs as bps
    from bluesky import preprocessors as bpp
    from ophyd import Component, Device, Kind, Signal
except ImportError as missing:  # the facility stack is an extra
    from optics_twin.extras import require

    require("bluesky", "rl.plans")
    raise missing

from optics_twin.errors import UsageError
from rl.env import wmae
from rl.hardware import AutoExposure, FieldSpot, ImageSpot, SpotReading, as_axes


class AlignerReadout(Device):
    """What the aligner saw and did at each reading, recorded beside the motors and the camera."""

    step = Component(Signal, value=0, kind=Kind.hinted)
    wmae = Component(Signal, value=float("nan"), kind=Kind.hinted)
    target = Component(Signal, value=[0.0] * 4, kind=Kind.normal)
    attention = Component(Signal, value=[0.0], kind=Kind.normal)
    message = Component(Signal, value="", kind=Kind.normal)


class _PlanTask:
    """The few things an aligner asks of its task, from the motors: ranges, steps, scaling."""

    def __init__(self, beamline, beta: float = 2.0):
        self.low, self.high = beamline.dof_bounds
        self.steps_per_action = beamline.dof_steps
        self.n_dofs = len(self.low)
        self.beta = beta
        self.backend = type("PlanBackend", (), {"beamline": beamline})()

    def normalised(self, dofs):
        return (2.0 * (dofs - self.low) / (self.high - self.low) - 1.0).astype(np.float32)


def align(
    aligner,
    motors: dict,
    camera,
    target,
    epsilon: float = 0.05,
    max_steps: int = 10,
    travel_cap: float | None = None,
    readout: AlignerReadout | None = None,
    md: dict | None = None,
    tolerance=None,
    *,
    beamline=None,
    exposure: AutoExposure | None = None,
):
    """The alignment plan (see the module docstring).

    Args:
        aligner: an :class:`rl.aligners.Aligner` (its ``propose`` returns actions in [-1, 1] per DOF).
        motors: DOF name -> :class:`rl.hardware.Axis` (a device with its unit, zero and sign) or a bare
            settable device in the DOF's unit (mm or degrees from nominal), in the beamline's DOF order.
        camera: a :class:`rl.hardware.FieldSpot` or :class:`rl.hardware.ImageSpot`, or a detector whose
            reading has ``cx``, ``cy``, ``a``, ``b`` fields in mm (the twin's ``TwinCamera``).
        target: ``[cx, cy, a, b]`` mm. epsilon: success threshold on WMAE, mm. tolerance: an
            :class:`rl.tolerance.Tolerance` also required, per quantity (the message says what is out).
        travel_cap: largest move of any motor per step, as a fraction of its step size (default 1).
        beamline: the model the aligner was made for (its DOFs, ranges and steps; the dry run's
            predictions); default ``camera.beamline`` where the camera has one.
        exposure: an :class:`rl.hardware.AutoExposure` to bring saturated or dim frames into range.
    Returns (through ``yield from``): a dict with ``success``, ``steps``, ``wmae`` and ``message``.
    """
    spot = camera if isinstance(camera, FieldSpot | ImageSpot) else FieldSpot(camera)
    beamline = beamline if beamline is not None else getattr(spot.detector, "beamline", None)
    if beamline is None:
        raise UsageError(
            "align needs the beamline the aligner was made for: pass beamline=optics_twin.load(FILE) "
            f"(the camera {getattr(spot.detector, 'name', spot.detector)!r} does not carry one)"
        )
    names = beamline.dof_names
    axes = as_axes(beamline, motors)
    dof_of = dict(zip(names, beamline.dofs, strict=True))
    task = _PlanTask(beamline)
    readout = readout or AlignerReadout(name="aligner")
    target = np.asarray(target, float)
    cap = (travel_cap if travel_cap is not None else 1.0) * task.steps_per_action
    metadata = {
        "plan_name": "align",
        "aligner": getattr(aligner, "name", type(aligner).__name__),
        "target": target.tolist(),
        "epsilon": epsilon,
        "max_steps": max_steps,
        "travel_cap": cap.tolist(),
        "dof_names": names,
        # in dof_names' order (a start document's keys may not hold the DOFs' dots)
        "motors": [getattr(a.device, "name", str(a.device)) for a in axes.values()],
        "motor_units": [a.unit or dof_of[n].unit for n, a in axes.items()],
        "motor_zeros": [a.zero for a in axes.values()],
        "hints": {"dimensions": [(["aligner_step"], "primary")]},
        **(md or {}),
    }
    outcome = {"success": False, "steps": 0, "wmae": float("inf"), "message": ""}
    devices = [spot.detector, *(a.device for a in axes.values()), readout]

    def aligned(error: float, state) -> bool:
        return error <= epsilon and (tolerance is None or bool(tolerance.within(state, target)[0]))

    def where(commanded):
        """(plan) The DOF offsets the encoders read (the commanded ones in a dry run)."""
        offsets = []
        for name, wanted in zip(names, commanded, strict=True):
            position = yield from bps.rd(axes[name].device, default_value=None)
            offsets.append(wanted if position is None else axes[name].to_offset(dof_of[name], float(position)))
        return np.array(offsets, float)

    def move(offsets):
        args = [
            x for n, o in zip(names, offsets, strict=True) for x in (axes[n].device, axes[n].to_device(dof_of[n], o))
        ]
        yield from bps.mv(*args)

    def measure(dofs, at_start: bool):
        """(plan) Trigger and read the spot, bringing the exposure into range first; returns the reading
        (the model's prediction where no device answers: a dry run) and notes on exposure changes."""
        changes: list[tuple[float, float, str]] = []

        def notes():  # one note for all the changes of this frame: first -> last exposure, and why
            if not changes:
                return []
            why = ", ".join(dict.fromkeys(c[2] for c in changes))
            count = f", {len(changes)} changes" if len(changes) > 1 else ""
            return [f"exposure {changes[0][0]:g} -> {changes[-1][1]:g} {exposure.unit} ({why}{count})"]

        for _ in range((exposure.max_changes if exposure else 0) + 1):
            yield from bps.trigger(spot.detector, wait=True)
            reading = yield from spot.read()
            if reading is None:  # bluesky's simulators answer no message: the model stands in
                state, valid = beamline.state(np.asarray(dofs, float)[None])
                return SpotReading(np.asarray(state[0], float), bool(valid[0])), ["dry run: the model's spot"]
            if exposure is None:
                return reading, notes()
            current = yield from bps.rd(exposure.signal, default_value=None)
            change = None if current is None else exposure.next(float(current), reading, at_start)
            if change is None:
                return reading, notes()
            yield from bps.mv(exposure.signal, change[0])
            changes.append((float(current), change[0], change[1]))
        return reading, notes()

    saturation_note = "the camera saturated: its spot sizes cannot be trusted; lower the exposure and rerun"

    @bpp.run_decorator(md=metadata)
    def inner():
        dofs = yield from where(np.zeros(len(names)))
        reading, notes = yield from measure(dofs, at_start=True)
        state, beam = reading.state, reading.beam
        if not beam:
            outcome["message"] = "no beam on the camera at the start: nothing to align"
            yield from _record(readout, 0, float("inf"), target, None, _join(notes, outcome["message"]), devices)
            return
        error = float(wmae(state, target))
        if reading.saturated:  # a saturated frame's sizes are never trusted
            outcome["message"] = f"at the start, {saturation_note}"
            yield from _record(readout, 0, error, target, None, _join(notes, outcome["message"]), devices)
            return
        yield from _record(readout, 0, error, target, None, _join(notes, ""), devices)
        aligner.reset(task, dofs[None].copy(), state[None].copy(), target[None].copy())
        good = dofs.copy()
        active = np.ones(1, bool)
        for k in range(1, max_steps + 1):
            if aligned(error, state):
                break
            actions = np.asarray(aligner.propose(active), float)[0]
            if actions.shape != (len(names),) or not np.isfinite(actions).all():
                outcome["message"] = f"the aligner proposed no finite move at step {k}: stopped where last measured"
                yield from _record(readout, k, error, target, None, outcome["message"], devices)
                break
            wanted = np.clip(dofs + np.clip(actions * task.steps_per_action, -cap, cap), task.low, task.high)
            try:
                yield from move(wanted)
                dofs = yield from where(wanted)
                reading, notes = yield from measure(dofs, at_start=False)
                state, beam = reading.state, reading.beam
            except Exception:  # a motor or the camera failed mid-step: put back what moved, then fail the run
                yield from _return_to(axes, dof_of, names, good)
                raise
            outcome["steps"] = k
            aligner.observe(active, dofs[None].copy(), state[None].copy(), np.array([beam]))
            if not beam:
                outcome["message"] = f"beam lost at step {k}: moved back to the last position where it was seen"
                message = _join(notes, outcome["message"])
                yield from _record(readout, k, float("inf"), target, _attention(aligner), message, devices)
                yield from move(good)
                return
            good = dofs.copy()
            error = float(wmae(state, target))
            if reading.saturated:  # a saturated frame's sizes are never trusted
                outcome["message"] = f"at step {k}, {saturation_note}"
                message = _join(notes, outcome["message"])
                yield from _record(readout, k, error, target, _attention(aligner), message, devices)
                break
            yield from _record(readout, k, error, target, _attention(aligner), _join(notes, ""), devices)
        outcome["wmae"] = error
        if outcome["message"]:  # stopped early, said why
            return
        outcome["success"] = aligned(error, state)
        if outcome["success"]:
            outcome["message"] = "aligned"
        elif tolerance is not None and not tolerance.within(state, target)[0]:
            outcome["message"] = f"not within tolerance after {max_steps} steps: {tolerance.misses(state, target)}"
        else:
            outcome["message"] = f"not within {epsilon} mm after {max_steps} steps"

    yield from inner()
    return outcome


def _join(notes: list[str], message: str) -> str:
    return "; ".join([*notes, message] if message else notes)


def _return_to(axes: dict, dof_of: dict, names, offsets):
    """Move every device that is not at its last measured position back there; one that fails stays."""
    for name, offset in zip(names, offsets, strict=True):
        axis, dof = axes[name], dof_of[name]
        try:
            position = yield from bps.rd(axis.device, default_value=None)
            if position is None or not np.isclose(axis.to_offset(dof, float(position)), offset):
                yield from bps.mv(axis.device, axis.to_device(dof, offset))
        except Exception:  # noqa: BLE001  (the device that failed: the others still go back)
            continue


def _attention(aligner):
    weights = getattr(aligner, "last_attention", None)
    return None if weights is None else np.asarray(weights)[0]


def _record(readout, step, error, target, attention, message, devices):
    readout.step.put(step)
    readout.wmae.put(error)
    readout.target.put(np.asarray(target, float).tolist())  # lists: every document is JSON
    readout.attention.put([0.0] if attention is None else np.asarray(attention, float).ravel().tolist())
    readout.message.put(message)
    yield from bps.create(name="primary")
    for device in devices:
        yield from bps.read(device)
    yield from bps.save()
