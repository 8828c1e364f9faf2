"""``python -m optics_twin.trace``: the table, the JSON object, --set, and bad options."""

import argparse
import json
import subprocess
import sys

import pytest

from optics_twin.trace import main
from tests.conftest import SYSTEM1, SYSTEM2


def run_json(capsys, *args):
    assert main([*args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_table_output_for_system1():
    proc = subprocess.run([sys.executable, "-m", "optics_twin.trace", str(SYSTEM1)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    for word in ("cx", "cy", "rays arrived", "1024 / 1024", "mm"):
        assert word in proc.stdout


def test_json_has_the_documented_keys(capsys):
    report = run_json(capsys, str(SYSTEM2), "--set", "m1.tilt_x=0.05", "--rays", "4096")
    assert set(report) >= {"state", "ellipse", "rays", "lost", "beam_lost"}
    assert len(report["state"]) == 4 and report["beam_lost"] is False
    assert set(report["ellipse"]) == {"major", "minor", "angle_deg"}
    assert report["rays"]["launched"] == 4096 and report["rays"]["arrived"] == 4096
    assert set(report["lost"]) == {"m1", "m2", "m3", "m4", "m5", "detector"}


def test_set_moves_the_spot_by_two_theta_l(capsys):
    nominal = run_json(capsys, str(SYSTEM1))["state"]
    moved = run_json(capsys, str(SYSTEM1), "--set", "m2.tilt_y=0.1")["state"]
    # m2 is the last mirror, 67.5 mm before the sensor: an in-plane tilt moves the spot by ~2 theta L
    assert abs(moved[0] - nominal[0]) == pytest.approx(67.5 * 2 * 0.1 * 3.14159265 / 180, rel=0.05)


def test_lost_beam_is_reported_not_crashed(capsys):
    report = run_json(capsys, str(SYSTEM1), "--set", "m1.tilt_x=2")
    assert report["beam_lost"] is True and report["state"] is None
    assert report["lost"]["detector"] + report["lost"]["m2"] > 0


@pytest.mark.parametrize(
    "args, text",
    [
        (["--set", "m9.tilt_x=1"], "unknown element 'm9'"),
        (["--set", "m1.spin=1"], "unknown field 'spin'"),
        (["--set", "m1.tilt_x"], "expected ELEMENT.FIELD=VALUE"),
        (["--set", "m1.tilt_x=abc"], "not a number"),
    ],
)
def test_bad_options_exit_2(capsys, args, text):
    assert main([str(SYSTEM1), *args]) == 2
    assert text in capsys.readouterr().err


def test_an_option_out_of_its_range_is_named_in_one_line(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([str(SYSTEM1), "--rays", "3"])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and "--rays" in err and "must be in [16" in err and len(err.splitlines()) == 1


def test_an_output_files_missing_folder_is_made_and_a_file_in_the_way_is_refused(tmp_path):
    import argparse

    from optics_twin import cli

    target = tmp_path / "new" / "deeper" / "x.pt"
    assert cli.output_file(str(target)) == str(target)
    assert target.parent.is_dir() and not target.exists()
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with pytest.raises(argparse.ArgumentTypeError, match="cannot be created"):
        cli.output_file(str(blocker / "x.pt"))


@pytest.mark.parametrize(
    "module, command",
    [
        ("optics_twin.trace", None),
        ("optics_twin.calibrate.__main__", "fit"),
        ("optics_twin.calibrate.__main__", "report"),
        ("rl.train", None),
        ("rl.evaluate", None),
        ("rl.benchmark", None),
        ("rl.transfer", "matrix"),
        ("rl.transfer", "spread"),
    ],
)
def test_help_shows_a_default_only_where_there_is_one(module, command):
    import importlib

    parser = importlib.import_module(module).build_parser()
    if command:  # a subcommand's own --help
        parser = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices[command]
    text = parser.format_help()
    assert "(default: None)" not in text
    assert text.count("(default:") >= 1
