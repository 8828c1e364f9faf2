"""Alignment as a Bluesky plan: any aligner (a trained agent, the model-based one) driving motors and a camera.

    from bluesky import RunEngine
    from optics_twin.devices import SimulatedBeamline
    from rl.plans import align
    RE = RunEngine()
    RE(align(aligner, sim.motors, sim.camera, target=[0.1, -0.2, 0.12, 0.1], epsilon=0.05, max_steps=10))

The plan reads the camera, asks the aligner for the next move, keeps it inside the motors' soft limits
and a per-step travel cap, moves (the motors settle), reads again, and stops when the WMAE to the
target is within epsilon or the steps are spent. When the camera sees no beam it moves back to the
last position where it did and stops, with a message. Every reading is one event of one run with
the motor positions, the camera's spot, and an ``aligner`` device holding the step, the target, the
WMAE and (for the attention actor) the attention weights; the start document says which aligner,
target, epsilon and limits were used. The same plan runs on the twin's simulated devices and, with
the devices swapped for a facility's (docs/beamline-use.md), on the machine.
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

from rl.env import wmae


class AlignerReadout(Device):
    """What the aligner saw and did at each reading, recorded beside the motors and the camera."""

    step = Component(Signal, value=0, kind=Kind.hinted)
    wmae = Component(Signal, value=float("nan"), kind=Kind.hinted)
    target = Component(Signal, value=np.zeros(4), kind=Kind.normal)
    attention = Component(Signal, value=np.zeros(1), kind=Kind.normal)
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
):
    """The alignment plan (see the module docstring).

    Args:
        aligner: an :class:`rl.aligners.Aligner` (its ``propose`` returns actions in [-1, 1] per DOF).
        motors: DOF name -> positioner, in the beamline's DOF order; camera: a
            :class:`~optics_twin.devices.TwinCamera` or anything with the same readings.
        target: ``[cx, cy, a, b]`` mm. epsilon: success threshold on WMAE, mm. tolerance: an
            :class:`rl.tolerance.Tolerance` also required, per quantity (the message says what is out).
        travel_cap: largest move of any motor per step, as a fraction of its step size (default 1).
    Returns (through ``yield from``): a dict with ``success``, ``steps``, ``wmae`` and ``message``.
    """
    beamline = camera.beamline
    names = beamline.dof_names
    if list(motors) != names:
        raise ValueError(f"motors must be the beamline's DOFs in order: {names}")
    task = _PlanTask(beamline)
    readout = readout or AlignerReadout(name="aligner")
    target = np.asarray(target, float)
    cap = (travel_cap if travel_cap is not None else 1.0) * task.steps_per_action
    devices = [camera, *motors.values(), readout]
    metadata = {
        "plan_name": "align",
        "aligner": getattr(aligner, "name", type(aligner).__name__),
        "target": target.tolist(),
        "epsilon": epsilon,
        "max_steps": max_steps,
        "travel_cap": cap.tolist(),
        "dof_names": names,
        **(md or {}),
    }
    outcome = {"success": False, "steps": 0, "wmae": float("inf"), "message": ""}

    def aligned(error: float, state) -> bool:
        return error <= epsilon and (tolerance is None or bool(tolerance.within(state, target)[0]))

    def saturated() -> bool:  # a camera that reports saturation (the twin's does; an EPICS one may not)
        signal = getattr(camera, "saturated", None)
        return bool(signal.get()) if signal is not None and hasattr(signal, "get") else False

    saturation_note = "the camera saturated: its spot sizes cannot be trusted; lower the exposure and rerun"

    @bpp.run_decorator(md=metadata)
    def inner():
        dofs = np.array([motors[n].position for n in names])  # the encoders' readback
        yield from bps.trigger(camera, wait=True)
        state, beam = camera.state()
        if not beam:
            outcome["message"] = "no beam on the camera at the start: nothing to align"
            yield from _record(readout, 0, float("inf"), target, None, outcome["message"], devices)
            return
        error = float(wmae(state, target))
        if saturated():
            outcome["message"] = f"at the start, {saturation_note}"
            yield from _record(readout, 0, error, target, None, outcome["message"], devices)
            return
        yield from _record(readout, 0, error, target, None, "", devices)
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
                yield from bps.mv(*[arg for n, value in zip(names, wanted, strict=True) for arg in (motors[n], value)])
                dofs = np.array([motors[n].position for n in names])
                yield from bps.trigger(camera, wait=True)
                state, beam = camera.state()
            except Exception:  # a motor or the camera failed mid-step: put back what moved, then fail the run
                yield from _return_to(motors, names, good)
                raise
            outcome["steps"] = k
            aligner.observe(active, dofs[None].copy(), state[None].copy(), np.array([beam]))
            if not beam:
                outcome["message"] = f"beam lost at step {k}: moved back to the last position where it was seen"
                yield from _record(readout, k, float("inf"), target, _attention(aligner), outcome["message"], devices)
                yield from bps.mv(*[arg for n, value in zip(names, good, strict=True) for arg in (motors[n], value)])
                return
            good = dofs.copy()
            error = float(wmae(state, target))
            if saturated():
                outcome["message"] = f"at step {k}, {saturation_note}"
                yield from _record(readout, k, error, target, _attention(aligner), outcome["message"], devices)
                break
            yield from _record(readout, k, error, target, _attention(aligner), "", devices)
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


def _return_to(motors: dict, names, positions):
    """Move every motor that is not at its last measured position back there; one that fails stays."""
    for name, position in zip(names, positions, strict=True):
        motor = motors[name]
        try:
            if not np.isclose(motor.position, position):
                yield from bps.mv(motor, position)
        except Exception:  # noqa: BLE001  (the motor that failed: the others still go back)
            continue


def _attention(aligner):
    weights = getattr(aligner, "last_attention", None)
    return None if weights is None else np.asarray(weights)[0]


def _record(readout, step, error, target, attention, message, devices):
    readout.step.put(step)
    readout.wmae.put(error)
    readout.target.put(np.asarray(target, float))
    readout.attention.put(np.zeros(1) if attention is None else np.asarray(attention, float))
    readout.message.put(message)
    yield from bps.create(name="primary")
    for device in devices:
        yield from bps.read(device)
    yield from bps.save()
