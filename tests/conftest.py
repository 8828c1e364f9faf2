"""Shared helpers: small beamlines built in code, and the reference data that ships in data/reference."""

from __future__ import annotations

import copy
import functools
import os
from pathlib import Path

import pytest

from optics_twin.beamline import Beamline
from optics_twin.schema import parse_beamline

os.environ.setdefault("TQDM_DISABLE", "1")  # progress bars are for people, not test logs

REPO = Path(__file__).resolve().parents[1]
REFERENCE = REPO / "data" / "reference"
BEAMLINES = REPO / "beamlines"
SYSTEM1 = BEAMLINES / "system1.yaml"
SYSTEM2 = BEAMLINES / "system2.yaml"
KB = BEAMLINES / "kb_synchrotron.yaml"


@functools.cache
def committed(name: str) -> Beamline:
    """A committed beamline (``beamlines/<name>.yaml``), loaded once per test run. Beamlines are not changed
    by tracing or by ``with_*`` copies; a test that needs to edit one loads its own."""
    from optics_twin.beamline import load

    return load(BEAMLINES / f"{name}.yaml")


def tiny_train_config(run_dir, **changes):
    """An rl.train config for system1 small enough for a test (a few hundred steps, hidden 32)."""
    from rl.train import TrainConfig

    config = TrainConfig(
        beamline=str(REPO / "beamlines" / "system1.yaml"),
        total_steps=320,
        num_envs=16,
        learning_starts=160,
        eval_every=160,
        eval_episodes=8,
        run_dir=str(run_dir),
        buffer_episodes=200,
    )
    config.ddpg.hidden = 32
    for key, value in changes.items():
        setattr(config, key, value)
    return config


def make_beamline(raw: dict) -> Beamline:
    """A Beamline from an in-memory YAML-shaped dict (validated exactly as a file would be)."""
    return Beamline(parse_beamline(copy.deepcopy(raw), "<test>"), "<test>")


def collimated_onto(element: dict, detector_pose: dict, *, waist=1.0, divergence=0.0, width=50.0, rays=4096) -> dict:
    """A collimated beam along +z from the origin onto one ``element``, then a square detector."""
    return {
        "name": "test",
        "rays": rays,
        "source": {
            "type": "gaussian",
            "position": [0, 0, 0],
            "direction": [0, 0, 1],
            "waist": waist,
            "divergence": divergence,
        },
        "elements": [element],
        "detector": {"pose": detector_pose, "width": width, "height": width},
    }


@pytest.fixture
def reference_dir() -> Path:
    """The paper's Zemax samples, committed with the repository (data/reference/README.md)."""
    return REFERENCE


@pytest.fixture(autouse=True)
def _torch_default_dtype_is_left_as_found():
    """A test must not leave torch's default dtype changed (importing Xopt's BoTorch generators sets it to
    float64 process-wide): later tests' float32 networks would then meet float64 inputs."""
    import torch

    before = torch.get_default_dtype()
    yield
    changed = torch.get_default_dtype()
    torch.set_default_dtype(before)
    assert changed == before, f"the test left torch's default dtype at {changed} (was {before})"


def each_says_in_one_line(commands: dict, what: str, says: str, path, capsys) -> None:
    """Every command refuses the file: exit 2, one line with ``says`` and the file's path, no traceback."""
    for name, command in commands.items():
        capsys.readouterr()
        assert command() == 2, (what, name)
        err = capsys.readouterr().err.strip()
        assert says in err and str(path) in err, (what, name, err)
        assert "Traceback" not in err and len(err.splitlines()) == 1, (what, name, err)
