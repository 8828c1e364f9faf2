"""The API examples in examples/ run as written, from the repository root."""

import os
import subprocess
import sys

import pytest

from tests.conftest import REPO

EXAMPLES = sorted((REPO / "examples").glob("*.py"))
SLOW = {"train_a_small_agent.py", "calibrate_to_samples.py"}


@pytest.mark.parametrize(
    "example",
    [
        pytest.param(p, marks=pytest.mark.slow, id=p.name) if p.name in SLOW else pytest.param(p, id=p.name)
        for p in EXAMPLES
    ],
)
def test_example_runs(example):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "TQDM_DISABLE": "1"}
    done = subprocess.run(
        [sys.executable, str(example)], cwd=REPO, env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip()


def test_there_are_three_to_five_examples():
    assert 3 <= len(EXAMPLES) <= 5
