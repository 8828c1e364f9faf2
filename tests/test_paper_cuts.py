"""A shipped checkpoint evaluates from any folder and leaves the committed tree as it was."""

import shutil

import pytest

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


def test_every_committed_beamline_traces_without_a_hint(capsys):
    from optics_twin.trace import main as trace

    for path in sorted((REPO / "beamlines").glob("*.yaml")):
        if path.stem.startswith("randomization"):
            continue  # randomisation specs, not beamlines
        assert trace([str(path)]) == 0, path.name
        captured = capsys.readouterr()
        assert captured.err == "", (path.name, captured.err)
        assert "write '" not in captured.out and "hint" not in captured.out.lower(), path.name


def test_the_camera_frame_says_where_it_went_and_is_smooth(tmp_path, capsys):
    import numpy as np

    from optics_twin.trace import main as trace

    frame = tmp_path / "frame.npy"
    assert trace([str(REPO / "beamlines" / "system1.yaml"), "--frame", str(frame), "--seed", "1"]) == 0
    assert f"wrote the camera frame {frame}" in capsys.readouterr().err
    image = np.load(frame).astype(float) - 100.0  # the camera's background
    peak = np.unravel_index(np.argmax(image), image.shape)
    core = image[peak[0] - 3 : peak[0] + 4, peak[1] - 3 : peak[1] + 4]
    # near the peak the pixels scatter like the shot noise of their own counts (sqrt N), not like a few
    # hundred rays dotted over the spot (1 024 rays gave pixels of 0 beside pixels of thousands)
    assert core.min() > 0.5 * core.max()


def test_an_output_file_that_exists_needs_overwrite(tmp_path, capsys):
    from optics_twin.trace import main as trace

    frame = tmp_path / "frame.npy"
    frame.write_bytes(b"a result of an earlier run")
    with pytest.raises(SystemExit) as refused:  # refused by the parser, before any work
        trace([str(REPO / "beamlines" / "system1.yaml"), "--frame", str(frame)])
    assert refused.value.code == 2 and "exists; pass --overwrite" in capsys.readouterr().err
    assert frame.read_bytes() == b"a result of an earlier run"
    assert trace([str(REPO / "beamlines" / "system1.yaml"), "--frame", str(frame), "--overwrite"]) == 0
    assert frame.read_bytes() != b"a result of an earlier run"


def test_a_read_only_output_folder_is_one_line_before_any_work(tmp_path, monkeypatch, capsys):
    """(As root every folder is writable, so the read-only folder is simulated at os.access.)"""
    import os

    from optics_twin import cli
    from optics_twin.trace import main as trace

    locked = tmp_path / "locked"
    locked.mkdir()
    real = os.access
    monkeypatch.setattr(cli.os, "access", lambda p, mode: False if str(p) == str(locked) else real(p, mode))
    for option, name in (("--frame", "f.png"), ("--save", "r.rrd")):
        with pytest.raises(SystemExit) as refused:
            trace([str(REPO / "beamlines" / "system1.yaml"), option, str(locked / name)])
        assert refused.value.code == 2
        err = capsys.readouterr().err
        assert "cannot write into" in err and len(err.strip().splitlines()) == 1, err
    assert list(locked.iterdir()) == []


def test_a_results_folder_that_holds_results_needs_overwrite(tmp_path, capsys):
    from rl.benchmark import build_parser

    folder = tmp_path / "table"
    folder.mkdir()
    (folder / "table.csv").write_text("earlier,results\n")
    with pytest.raises(SystemExit) as refused:
        build_parser().parse_args(["--quick", "--methods", "NM", "--out", str(folder)])
    assert refused.value.code == 2 and "holds results already" in capsys.readouterr().err
    assert build_parser().parse_args(["--methods", "NM", "--out", str(folder), "--overwrite"]).overwrite
    assert build_parser().parse_args(["--methods", "NM", "--out", str(tmp_path / "new")]).out
