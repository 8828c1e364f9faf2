"""A shipped checkpoint evaluates from any folder and leaves the committed tree as it was."""

import shutil

from rl.evaluate import main as evaluate
from tests.conftest import REPO

AGENT = REPO / "checkpoints" / "agents" / "system1_agent.pt"


def test_a_shipped_agent_evaluates_from_elsewhere_into_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    before = sorted(p.name for p in AGENT.parent.iterdir())
    assert evaluate([str(AGENT), "--episodes", "3", "--seed", "0"]) == 0  # its beamline found in its repository
    assert sorted(p.name for p in AGENT.parent.iterdir()) == before
    assert list((tmp_path / "runs" / "evaluate").glob("system1_agent.eval_*.csv"))


def test_a_copied_agent_says_which_option_finds_its_beamline(tmp_path, monkeypatch, capsys):
    copy = tmp_path / "agent.pt"
    shutil.copy(AGENT, copy)
    monkeypatch.chdir(tmp_path)
    assert evaluate([str(copy), "--episodes", "3"]) == 2
    assert "pass --beamline" in capsys.readouterr().err
    assert evaluate([str(copy), "--episodes", "3", "--beamline", str(REPO / "beamlines" / "system1.yaml")]) == 0
