"""A model read as its camera reads it and, from the same trace, past that camera's edge.

A twin's camera stops seeing the beam where the machine's does. Whatever plans moves on the twin (the
model-based aligner), vets them (the sensor guard) or explores on it (training with a wider camera) needs
the spot beyond that edge too, while a spot the edge cuts must still read as the camera reads it (moments
of the rays on the sensor only), because that is what the machine reports there.

A :class:`CameraView` is that pair: a traced source whose detector is wider than the real camera (a
:class:`~optics_twin.Beamline`, or any traced backend with ``state_on_sensors``, randomised machines
included) and the real camera's ``(width, height)`` in mm. Every call traces once and reads twice
(:meth:`Beamline.state_on_sensors`): :meth:`CameraView.read` gives both readings, and
:meth:`CameraReading.past_the_edge` the camera's where it sees the beam and the wide one elsewhere.

States are the paper's ``[cx, cy, a, b]`` in mm; DOFs are offsets from nominal in mm and degrees.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch

from optics_twin.beamline import Beamline

UNBOUNDED_MM = 1e4
"""The shorter side (mm) of the sensor of :meth:`CameraView.unbounded`: far larger than any spot's walk."""


class CameraReading(NamedTuple):
    """One trace read through the real camera (``seen``, ``on_sensor``) and the wide one (``wide``,
    ``arrived``): (n, 4) states in mm and (n,) beam-arrived masks, numpy or torch as the DOFs were."""

    seen: Any
    on_sensor: Any
    wide: Any
    arrived: Any

    def past_the_edge(self) -> tuple[Any, Any]:
        """The camera's reading where it sees the beam, the wide camera's elsewhere, and where either did."""
        if isinstance(self.seen, torch.Tensor):
            on = self.on_sensor.bool()
            return torch.where(on[:, None], self.seen, self.wide), on | self.arrived.bool()
        on = np.asarray(self.on_sensor, bool)
        return np.where(on[:, None], self.seen, self.wide), on | np.asarray(self.arrived, bool)


class CameraView:
    """A model seen through its real camera and, from the same trace, through a wider one.

    Args:
        wide: a beamline (or a traced backend of one: ``RaytraceBackend``, ``RandomizedBackend``) whose
            detector is the wide camera.
        sensor: the real camera's ``(width, height)`` in mm, centred where the wide detector is and no
            larger than it.
    """

    def __init__(self, wide, sensor: tuple[float, float]):
        self.wide = wide
        self.beamline: Beamline = wide if isinstance(wide, Beamline) else wide.beamline  # the wide camera's
        self.sensor = (float(sensor[0]), float(sensor[1]))
        self.beamline.check_sensor(self.sensor)

    @classmethod
    def wider(cls, real: Beamline, factor: float) -> CameraView:
        """``real``'s camera and the same beamline's camera ``factor`` (>= 1) times as wide and as high."""
        return cls(real.with_wider_camera(factor), (real.detector.width, real.detector.height))

    @classmethod
    def unbounded(cls, real: Beamline) -> CameraView:
        """``real``'s camera and one so large (:data:`UNBOUNDED_MM`) that no spot walks off it: a model's state
        and gradients stay defined where the real camera's edge, or a machine that differs from it, cuts them."""
        return cls.wider(real, UNBOUNDED_MM / min(real.detector.width, real.detector.height))

    @property
    def dof_names(self) -> list[str]:
        return self.beamline.dof_names

    def read(self, dofs, **trace_options) -> CameraReading:
        """Both readings of one trace at ``dofs`` ((n, D) mm and degrees, numpy or torch; torch keeps the
        graph). ``trace_options`` go to ``state_on_sensors`` (e.g. ``n_rays`` for a beamline)."""
        (seen, on_sensor), (wide, arrived) = self.wide.state_on_sensors(dofs, [self.sensor, None], **trace_options)
        return CameraReading(seen, on_sensor, wide, arrived)

    def beyond(self, dofs, **trace_options) -> tuple[Any, Any]:
        """The wide camera's reading alone: ``(states (n, 4) mm, arrived (n,))``."""
        return self.wide.state_on_sensors(dofs, [None], **trace_options)[0]
