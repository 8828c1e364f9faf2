"""Backends: anything that maps a batch of DOF vectors to spot states and a beam-arrived mask.

One protocol, two implementations, swappable everywhere a backend is chosen (``--backend``):

* ``raytrace``: the twin itself, :meth:`optics_twin.Beamline.state`.
* ``surrogate``: an MLP distilled from the twin or fitted to measured samples
  (:mod:`optics_twin.surrogate`), checked against the beamline file it was made for.

A backend's ``state(dofs)`` takes (n, D) offsets from nominal in ``dof_names`` order (mm, degrees) and
returns ``(states (n, 4) mm, valid (n,) bool)`` as numpy arrays; rows where ``valid`` is False are beam
lost and their numbers are zero. Traced backends (this module's raytrace one and
``optics_twin.randomize.RandomizedBackend``) also read one trace through several cameras,
``state_on_sensors(dofs, sensors)``, which a :class:`~optics_twin.camera_view.CameraView` reads
(:class:`PastTheEdgeBackend` is built on one).
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np
import torch

from optics_twin.beamline import Beamline, load
from optics_twin.camera_view import CameraView
from optics_twin.errors import UsageError

BACKENDS = ("raytrace", "surrogate")


class Backend(Protocol):
    """What the environment and the benchmarks need of a backend."""

    name: str
    beamline: Beamline

    def state(self, dofs: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


class RaytraceBackend:
    """The ray-tracing twin as a backend (numpy in and out, no gradients)."""

    name = "raytrace"

    def __init__(self, beamline: Beamline, n_rays: int | None = None, dtype=torch.float64, device=None):
        self.beamline = beamline
        self.n_rays = n_rays
        self.dtype = dtype
        self.device = device
        self.last_flux: np.ndarray | None = None  # (n,) the last reading's flux on the first sensor (0-1)

    def state(self, dofs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.state_on_sensors(dofs, [None])[0]

    def state_on_sensors(self, dofs: np.ndarray, sensors) -> list[tuple[np.ndarray, np.ndarray]]:
        """:meth:`state` as several cameras read it, for one trace (:meth:`Beamline.state_on_sensors`);
        the flux (fraction of launched rays on the first sensor) is kept in ``last_flux``."""
        with torch.no_grad():
            answers = self.beamline.state_on_sensors(
                np.asarray(dofs, float), sensors, n_rays=self.n_rays, dtype=self.dtype, device=self.device, flux=True
            )
        self.last_flux = answers[0][0][..., 4].copy()
        return [(states[..., :4].copy(), valid) for states, valid in answers]


class PastTheEdgeBackend:
    """The real camera's reading wherever it sees the spot, and past its edge a wider camera's.

    ``view`` is a :class:`~optics_twin.camera_view.CameraView` whose wide side is a backend (raytrace or
    randomised) of the beamline with the wider camera (:meth:`~optics_twin.Beamline.with_wider_camera`):
    each batch is traced once and read through both. Through it a move that carries the spot off the
    sensor does not lose the beam, while a spot the sensor's edge cuts still reads as the real camera reads
    it. For training (``rl.train --camera-scale``).
    """

    def __init__(self, view: CameraView):
        self.view = view
        self.beamline = view.beamline  # its bounds: readings past the real sensor's edge are not clipped
        self.name = view.wide.name

    def new_episodes(self, rows: np.ndarray, n_total: int) -> None:
        if hasattr(self.view.wide, "new_episodes"):
            self.view.wide.new_episodes(rows, n_total)

    def state(self, dofs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.view.read(dofs).past_the_edge()


class SurrogateBackend:
    """A saved surrogate as a backend; refuses a checkpoint made for another beamline file.

    ``sensor_limits``: report the beam as lost when the predicted spot centre is off the detector's
    sensitive area (``detector.width`` x ``height``, mm), as a camera would. A surrogate fitted to
    measurements only ever saw spots on the sensor, and elsewhere extrapolates spots no camera could
    report; off by default, so that the paper's environment (its MLP as it is) stays as it was.
    """

    name = "surrogate"

    def __init__(self, beamline: Beamline, checkpoint: str | Path, device=None, sensor_limits: bool = False):
        from optics_twin.surrogate import load as load_surrogate

        self.beamline = beamline
        self.model = load_surrogate(checkpoint, device=device)
        self.model.check_beamline(beamline)
        self.sensor_limits = sensor_limits

    def state(self, dofs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        state, valid = self.model.predict(dofs)
        if self.sensor_limits:
            half = 0.5 * np.array([self.beamline.detector.width, self.beamline.detector.height])
            valid = valid & (np.abs(state[:, :2]) <= half).all(1)
            state = np.where(valid[:, None], state, 0.0)
        return state, valid


def make_backend(kind: str, beamline: Beamline | str | Path, surrogate: str | Path | None = None, **kwargs) -> Backend:
    """Build a backend by name (``raytrace`` or ``surrogate``; the latter needs a checkpoint path)."""
    if not isinstance(beamline, Beamline):
        beamline = load(beamline)
    if kind == "raytrace":
        return RaytraceBackend(beamline, **kwargs)
    if kind == "surrogate":
        if surrogate is None:
            raise UsageError("backend 'surrogate' needs a checkpoint (--surrogate CKPT)")
        return SurrogateBackend(beamline, surrogate, device=kwargs.get("device"))
    raise UsageError(f"unknown backend {kind!r}; expected one of {', '.join(BACKENDS)}")
