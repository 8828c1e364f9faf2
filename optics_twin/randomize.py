"""Domain randomisation: a batch of beamlines that differ from one file the way real machines differ from it.

A randomisation spec (YAML, documented in docs/sim2real.md) gives the one-sigma width of each kind of
error a machine hides, in physical units:

```yaml
poses: {translation: 0.3, tilt: 0.03}        # mm, degrees: every element's pose, fixed ones too
detector: {translation: 0.3, tilt: 0.05}     # mm, degrees
surfaces: {relative: 0.01}                   # radius / focal length, fraction
source: {translation: 0.2, tilt: 0.01, relative: 0.05}   # position mm, pointing deg, size fraction
motion: {scale: 0.03, cross: 0.02, lever: 0.2, wobble: 0.002}   # see below
readout: {scale: 0.02, offset: 0.003, noise: [0.002, 0.002, 0.001, 0.001]}   # size readout; noise per reading, mm
```

``motion`` perturbs each adjustable element's motion matrix (for the columns it adjusts): ``scale``
the diagonal (a motor moving more or less than it says, fraction), ``cross`` the other same-unit
entries (a stage not parallel to its axis), ``lever`` mm of translation per degree of tilt (a pivot
off the vertex), ``wobble`` degrees of tilt per mm of travel. ``readout.noise`` is added to every
reading (not to the configuration), as a camera's spot fit jitters.

:class:`RandomizedBeamline` draws one configuration per episode (``draw``), all of them traced as
one batch (``state``): it is the :class:`~optics_twin.calibrate.model.CalibrationModel` of the file
with one row of numbers per configuration, so every number that calibration can fit can be
randomised, and nothing is randomised that calibration cannot express.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from optics_twin.beamline import Beamline
from optics_twin.calibrate.errors import wmae
from optics_twin.calibrate.model import GROUPS, CalibrationModel
from optics_twin.schema import BeamlineError

SPEC_FIELDS = {
    "poses": ("translation", "tilt"),
    "detector": ("translation", "tilt"),
    "surfaces": ("relative",),
    "source": ("translation", "tilt", "relative"),
    "motion": ("scale", "cross", "lever", "wobble"),
    "readout": ("scale", "offset", "noise"),
}


@dataclass
class RandomizationSpec:
    """Widths (one sigma) of each randomised number, in its unit; see the module docstring."""

    widths: dict  # group -> field -> width (noise: 4 numbers)

    @classmethod
    def read(cls, path: str | Path) -> RandomizationSpec:
        from optics_twin.schema import read_yaml

        raw, _ = read_yaml(path, "randomisation spec")
        return cls.parse(raw, str(path))

    @classmethod
    def parse(cls, raw, where: str = "<spec>") -> RandomizationSpec:
        if not isinstance(raw, dict):
            raise BeamlineError(f"{where}: a randomisation spec is a mapping of groups ({', '.join(SPEC_FIELDS)})")
        widths = {}
        for group, fields in raw.items():
            if group not in SPEC_FIELDS:
                raise BeamlineError(f"{where}: unknown group {group!r}; expected {', '.join(SPEC_FIELDS)}")
            if not isinstance(fields, dict):
                raise BeamlineError(f"{where}: group {group!r} must map fields to widths")
            for field, value in fields.items():
                if field not in SPEC_FIELDS[group]:
                    raise BeamlineError(f"{where}: {group}.{field} is not a field; expected {SPEC_FIELDS[group]}")
                values = np.atleast_1d(np.asarray(value, float)) if not isinstance(value, str) else None
                expected = 4 if field == "noise" else 1
                if values is None or values.size != expected or not np.isfinite(values).all() or (values < 0).any():
                    raise BeamlineError(
                        f"{where}: {group}.{field} must be {expected} finite width(s) >= 0, got {value!r}"
                    )
            widths[group] = dict(fields)
        return cls(widths)

    def width(self, group: str, field: str) -> float:
        return float(self.widths.get(group, {}).get(field, 0.0))

    @property
    def noise(self) -> np.ndarray:
        return np.asarray(self.widths.get("readout", {}).get("noise", [0.0] * 4), float).reshape(4)


def _parameter_width(spec: RandomizationSpec, parameter) -> float:
    """The spec's width for one calibration parameter, in that parameter's own unit."""
    group, name, unit = parameter.group, parameter.name, parameter.unit
    if group in ("poses", "detector"):
        return spec.width(group, "tilt" if unit == "deg" else "translation")
    if group == "surfaces":
        return spec.width("surfaces", "relative")
    if group == "source":
        if name.startswith("source.position"):
            return spec.width("source", "translation")
        if name.startswith("source.direction"):
            return spec.width("source", "tilt")
        return spec.width("source", "relative")
    if group == "motion":
        row, column = name[name.index("[") + 1 : -1].split(",")
        if unit == "mm/deg":
            return spec.width("motion", "lever")
        if unit == "deg/mm":
            return spec.width("motion", "wobble")
        return spec.width("motion", "scale" if row == column else "cross")
    if group == "readout":
        return spec.width("readout", "scale" if ".scale." in name else "offset")
    return 0.0


class RandomizedBeamline:
    """Configurations of one beamline drawn around it (or around a calibration of it); see the module docstring.

    ``theta_center`` (optional) is the calibration vector to randomise around, for a file that is the
    drawing; a calibrated file already holds its fitted numbers, so the default (zeros) is right there.
    """

    def __init__(self, beamline: Beamline, spec: RandomizationSpec, n_rays: int | None = None):
        self.beamline, self.spec = beamline, spec
        groups = tuple(g for g in GROUPS if g in spec.widths)
        self.model = CalibrationModel(beamline, groups or GROUPS, n_rays=n_rays or beamline.n_rays)
        widths = np.array([_parameter_width(spec, p) for p in self.model.parameters])
        # theta is in units of each parameter's prior width; relative widths act on log-parameters
        self.scale = widths / np.array([p.sigma for p in self.model.parameters])
        self.configurations = np.zeros((0, self.model.size))

    @property
    def randomised(self) -> list[str]:
        """Names of the numbers that vary (non-zero width)."""
        return [p.name for p, s in zip(self.model.parameters, self.scale, strict=True) if s > 0]

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` configurations (n, P): one row of the model's numbers per episode."""
        return rng.standard_normal((n, self.model.size)) * self.scale

    def state(self, dofs: np.ndarray, configurations: np.ndarray, rng: np.random.Generator | None = None):
        """States (n, 4) mm and valid (n,) of configuration i at DOFs i, as one batched trace; with
        ``rng``, each reading gets the spec's readout noise."""
        return self.state_on_sensors(dofs, configurations, [None], rng)[0]

    def state_on_sensors(self, dofs: np.ndarray, configurations: np.ndarray, sensors, rng=None) -> list:
        """:meth:`state` as several cameras read it (``sensors`` as in
        :meth:`optics_twin.Beamline.state_on_sensors`), for one trace; each reading of one spot gets the
        same readout noise, as one camera's frame would."""
        configurations_t, dofs_t = torch.as_tensor(configurations), torch.as_tensor(np.asarray(dofs, float))
        with torch.no_grad():
            traced = self.model.states_on_sensors(configurations_t, dofs_t, sensors)
        answers = [(states.numpy(), valid.numpy()) for states, valid in traced]
        if rng is None or not self.spec.noise.any():
            return answers
        noise = rng.standard_normal(answers[0][0].shape) * self.spec.noise
        return [(np.where(valid[:, None], states + noise, 0.0), valid) for states, valid in answers]


def spot_spread(beamline: Beamline, spec: RandomizationSpec, samples: int = 400, seed: int = 0) -> np.ndarray:
    """How far the spec's machines put the spot from the file's: WMAE (mm) between the file's state and
    one randomised machine's (readout noise included) at the same DOFs, one machine per sample, DOFs
    uniform in the ranges, for the samples where both see the beam.

    Compare it with the calibration's residual on its own samples: a spec whose spread is far below the
    residual does not cover the machine; one far above it asks a policy for robustness no machine needs.
    """
    randomized = RandomizedBeamline(beamline, spec)
    rng = np.random.default_rng(seed)
    low, high = beamline.dof_bounds
    dofs = rng.uniform(low, high, (samples, len(low)))
    centre, centre_valid = randomized.state(dofs, np.zeros((samples, randomized.model.size)))
    drawn, drawn_valid = randomized.state(dofs, randomized.draw(rng, samples), rng)
    both = centre_valid & drawn_valid
    return wmae(drawn[both], centre[both])


class RandomizedBackend:
    """A backend whose every episode is another machine: the environment calls ``new_episodes`` at reset.

    ``state(dofs)`` traces row i with configuration i of the current batch (one per environment), so a
    vectorised environment of N copies traces N different machines in one call.
    """

    name = "randomized"

    def __init__(self, beamline: Beamline, spec: RandomizationSpec, seed: int = 0, n_rays: int | None = None):
        self.beamline = beamline
        self.randomized = RandomizedBeamline(beamline, spec, n_rays)
        self.rng = np.random.default_rng(seed)
        self.configurations = self.randomized.draw(self.rng, 1)

    def new_episodes(self, rows: np.ndarray, n_total: int) -> None:
        """Draw new machines for the environments ``rows`` (indices into a batch of ``n_total``)."""
        if len(self.configurations) != n_total:
            self.configurations = self.randomized.draw(self.rng, n_total)
        self.configurations[rows] = self.randomized.draw(self.rng, len(rows))

    def state(self, dofs: np.ndarray):
        return self.state_on_sensors(dofs, [None])[0]

    def state_on_sensors(self, dofs: np.ndarray, sensors) -> list:
        """:meth:`state` as several cameras read it, for one trace (:meth:`RandomizedBeamline.state_on_sensors`)."""
        dofs = np.asarray(dofs, float)
        configurations = self.configurations
        if len(configurations) != len(dofs):  # not one row per environment (drawing starts and targets):
            configurations = np.zeros((len(dofs), configurations.shape[1]))  # the centre machine
        return self.randomized.state_on_sensors(dofs, configurations, sensors, self.rng)


class PerturbedBackend:
    """One machine drawn from a spec, the same for every reading: the file with one draw of the errors
    that calibration leaves (a stand-in for the real beamline its calibrated file describes), and the
    spec's readout noise on every reading. ``seed`` picks the machine and the noise."""

    name = "perturbed"

    def __init__(self, beamline: Beamline, spec: RandomizationSpec, seed: int = 0, n_rays: int | None = None):
        self.beamline = beamline
        self.randomized = RandomizedBeamline(beamline, spec, n_rays)
        self.rng = np.random.default_rng(seed)
        self.configuration = self.randomized.draw(self.rng, 1)

    def state(self, dofs: np.ndarray):
        dofs = np.asarray(dofs, float)
        return self.randomized.state(dofs, np.repeat(self.configuration, len(dofs), axis=0), self.rng)
