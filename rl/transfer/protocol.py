"""The sim-to-real protocol's data: the one split of the reference samples into a calibration part and a
machine part, and what is made from each (the machine stand-ins, the calibrated twin), with the reports that
size them (judges, spread). No training and no calibration ever sees the machine part (:mod:`rl.transfer`)."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from optics_twin.backends import RaytraceBackend, SurrogateBackend
from optics_twin.beamline import Beamline, load
from optics_twin.errors import UsageError
from optics_twin.reference import Dataset, read_dataset

SPLIT_SEED = 20261214
REFERENCE = Path("data/reference")  # committed with the repository (its README); commands run from its root


def split_indices(n: int, calibration_samples: int, seed: int = SPLIT_SEED) -> tuple[np.ndarray, np.ndarray]:
    """The one split: (calibration part, machine part) indices, disjoint, covering all ``n`` samples."""
    if not 0 < calibration_samples < n:
        raise UsageError(f"--calibration-samples {calibration_samples}: must be between 1 and {n - 1}")
    order = np.random.default_rng(seed).permutation(n)
    return np.sort(order[:calibration_samples]), np.sort(order[calibration_samples:])


def part_sha256(file_sha256: str, rows: np.ndarray) -> str:
    """The hash that names one part of a data file: its file's sha256 (hex) and the rows taken (int64)."""
    return hashlib.sha256(file_sha256.encode() + np.asarray(rows, np.int64).tobytes()).hexdigest()


def subset(data: Dataset, rows: np.ndarray, label: str) -> Dataset:
    digest = part_sha256(data.sha256, rows)
    return Dataset(
        f"{data.path} [{label}]", digest, data.convention, data.dofs[rows], data.states[rows], data.valid[rows]
    )


@dataclass
class Paths:
    system: str
    calibration_samples: int

    @property
    def beamline(self) -> Path:
        return Path("beamlines") / f"{self.system}.yaml"

    @property
    def calibrated(self) -> Path:
        return Path("beamlines") / f"{self.system}_calibrated_{self.calibration_samples}.yaml"

    @property
    def levers(self) -> Path:
        """The layout read from the calibration part's levers (``benchmarks.levers_layout --transfer-part``),
        where one is committed (system1)."""
        return Path("beamlines") / f"{self.system}_levers_{self.calibration_samples}.yaml"

    @property
    def machine(self) -> Path:
        return Path("checkpoints") / "surrogates" / f"{self.system}_machine.pt"

    @property
    def machine_twin(self) -> Path:
        return Path("beamlines") / f"{self.system}_machine_twin.yaml"

    @property
    def data(self) -> Path:
        return REFERENCE / f"{self.system}_zemax.npz"


def split_parts(paths: Paths) -> tuple[Beamline, Dataset, Dataset]:
    """The drawing, and the one split's calibration and machine parts of its reference data."""
    beamline = load(paths.beamline)
    data = read_dataset(paths.data, beamline)
    calibration_rows, machine_rows = split_indices(len(data.dofs), paths.calibration_samples)
    return (
        beamline,
        subset(data, calibration_rows, f"calibration part of split {SPLIT_SEED}"),
        subset(data, machine_rows, f"machine part of split {SPLIT_SEED}"),
    )


def prepare(paths: Paths, seed: int = 0, quick: bool = False) -> dict:
    """Split the reference data, fit the machine stand-in on the machine part and calibrate the drawing on
    the calibration part; write both and return what was measured."""
    from optics_twin.calibrate import FitSettings, calibrate, save
    from optics_twin.checkpoint_io import save_checkpoint
    from optics_twin.surrogate import FitConfig
    from optics_twin.surrogate import fit as fit_surrogate

    beamline, part, machine = split_parts(paths)
    config = FitConfig(seed=seed, epochs=50 if quick else 1000)
    source = {"kind": "data", "path": machine.path, "sha256": machine.sha256, "samples": len(machine.dofs)}
    checkpoint = fit_surrogate(machine.dofs, machine.states, machine.valid, beamline, config, source)
    save_checkpoint(paths.machine, checkpoint)
    settings = FitSettings(seed=seed, iterations=6 if quick else 40, restarts=0 if quick else 3)
    result = calibrate(beamline, part, holdout=0.0, seed=seed, settings=settings, show_progress=not quick)
    save(result, paths.calibrated)
    return {"machine_heldout_wmae": checkpoint["report"]["wmae_mean"], "machine_report": checkpoint["report"]}


def prepare_machine_twin(paths: Paths, seed: int = 0, quick: bool = False) -> dict:
    """Calibrate the drawing on the machine part (a seeded tenth held out) and write it as a traced
    machine stand-in; return its held-out error summary (mm)."""
    from optics_twin.calibrate import FitSettings, calibrate, save

    beamline, _, machine = split_parts(paths)
    settings = FitSettings(seed=seed, iterations=6 if quick else 40, restarts=0 if quick else 3)
    command = f"python -m rl.transfer machine-twin --system {paths.system}"
    result = calibrate(
        beamline,
        machine,
        holdout=0.1,
        max_samples=200 if quick else None,
        seed=seed,
        settings=settings,
        show_progress=not quick,
        command=command,
    )
    save(result, paths.machine_twin)
    return result.report["held_out"]


def judges_report(paths: Paths, limit: int | None = None) -> list[dict]:
    """How well each environment predicts machine samples it never saw (mm): the drawing, the calibrated
    twin and (where committed) the levers twin on the whole machine part, the MLP stand-in on its own
    held-out rows, the machine twin on its held-out tenth (``limit``: only the first rows of each, for
    quick checks). A judge whose error is near epsilon cannot tell an agent that reached epsilon from one
    that did not."""
    from optics_twin.calibrate import training_rows
    from optics_twin.calibrate.errors import error_summary
    from optics_twin.surrogate import load as load_surrogate

    nominal, _, machine = split_parts(paths)
    everything = (machine.dofs, machine.states, machine.valid)
    judged: list[tuple] = [
        ("drawing", paths.beamline, RaytraceBackend(nominal), everything, "the machine part"),
        ("calibrated twin", paths.calibrated, RaytraceBackend(load(paths.calibrated)), everything, "the machine part"),
    ]
    if paths.levers.is_file():
        judged.append(
            ("levers twin", paths.levers, RaytraceBackend(load(paths.levers)), everything, "the machine part")
        )
    mlp_rows = None
    if paths.machine.is_file():
        held = load_surrogate(paths.machine).checkpoint["heldout"]
        mlp_rows = (np.asarray(held["dofs"], float), np.asarray(held["states"], float), np.asarray(held["valid"], bool))
        mlp = SurrogateBackend(nominal, paths.machine)
        judged.append(("machine stand-in (MLP)", paths.machine, mlp, mlp_rows, "its held-out rows"))
    if paths.machine_twin.is_file():
        twin = load(paths.machine_twin)
        _, held_rows = training_rows(twin, machine)
        rows = (machine.dofs[held_rows], machine.states[held_rows], machine.valid[held_rows])
        same = mlp_rows is not None and np.array_equal(mlp_rows[0], rows[0])
        which = "the MLP's held-out rows" if same else "its held-out tenth"
        judged.append(("machine stand-in (twin)", paths.machine_twin, RaytraceBackend(twin), rows, which))
    out = []
    for name, path, backend, (dofs, states, valid), which in judged:
        dofs, states, valid = dofs[:limit], states[:limit], valid[:limit]
        predicted, predicted_valid = backend.state(dofs)
        summary = error_summary(predicted, predicted_valid, states, valid)
        out.append({"model": name, "file": str(path), "rows": which, **summary})
    return out


def calibration_part(paths: Paths) -> Dataset:
    """The calibration part of the one split: the only samples a calibration or a spec may look at."""
    return split_parts(paths)[1]


def spread_report(paths: Paths, spec_path: str, samples: int, seed: int) -> dict:
    """WMAE figures (mm): the spec's spread around the calibrated twin, and the twin's residual on the
    calibration part, so that a spec can be sized from what calibration left (docs/sim2real.md)."""
    from optics_twin.calibrate.errors import wmae
    from optics_twin.randomize import RandomizationSpec, spot_spread

    twin = load(paths.calibrated)
    spread = spot_spread(twin, RandomizationSpec.read(spec_path), samples, seed)
    if not len(spread):
        raise UsageError(f"{spec_path}: no random configuration of {paths.calibrated} saw the beam; raise --samples")
    part = calibration_part(paths)
    predicted, valid = RaytraceBackend(twin).state(part.dofs)
    both = valid & part.valid
    residual = wmae(predicted[both], part.states[both])
    return {"spread": _quantiles(spread), "residual": _quantiles(residual), "samples": (len(spread), len(residual))}


def _quantiles(values: np.ndarray) -> dict:
    return {"median": float(np.median(values)), "mean": float(values.mean()), "p90": float(np.quantile(values, 0.9))}


def refit_twin_size_readout(paths: Paths) -> dict:
    """Refit the calibrated twin's empirical size readout on the calibration part (its geometry kept)."""
    from optics_twin.calibrate import refit_size_readout, save

    part = calibration_part(paths)
    raw, _ = refit_size_readout(
        load(paths.calibrated), part, f"python -m rl.transfer size-readout --system {paths.system}"
    )
    save(raw, paths.calibrated)
    return raw["calibration"]["size_readout"]
