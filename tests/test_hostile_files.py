"""Datasets and randomisation specs that are well-formed files but wrong, generated field by field from good
ones, through every command that reads them: one line naming the file and what is wrong, exit 2, no traceback;
and no command writes over a file it reads."""

import numpy as np
import pytest
import yaml

from tests.conftest import REPO, SYSTEM1, each_says_in_one_line

CALIBRATED = str(REPO / "beamlines" / "system1_calibrated.yaml")
SPEC = REPO / "beamlines" / "randomization.yaml"


def good_dataset():
    with np.load(REPO / "data" / "reference" / "system1_zemax.npz") as data:
        return {"params": data["params"][:60].copy(), "state": data["state"][:60].copy()}


def nan_row(d):
    d["params"][5, 3] = np.nan


def inf_state(d):
    d["state"][7, 0] = np.inf


DATASETS = [
    ("no state", lambda d: d.pop("state"), "no array 'state'"),
    ("params as text", lambda d: d.update(params=d["params"].astype(str)), "not plain numbers"),
    ("params of three dimensions", lambda d: d.update(params=d["params"][:, :, None]), "params"),
    ("a state of five columns", lambda d: d.update(state=np.column_stack([d["state"], d["state"][:, :1]])), "state"),
    ("eleven DOFs", lambda d: d.update(params=d["params"][:, :11]), "12 DOFs"),
    ("a NaN parameter", nan_row, "NaN"),
    ("an infinite state", inf_state, "NaN or inf"),
    ("rows that do not pair", lambda d: d.update(state=d["state"][:30]), "state"),
]


def run(main, args):
    try:
        return main(args)
    except SystemExit as refused:  # refused by the parser
        return refused.code


def dataset_commands(path, tmp_path):
    from optics_twin.calibrate.__main__ import main as calibrate
    from optics_twin.surrogate import main as surrogate

    return {
        "calibrate report": lambda: run(calibrate, ["report", CALIBRATED, "--data", str(path)]),
        "calibrate": lambda: run(calibrate, [str(SYSTEM1), "--data", str(path), "--out", str(tmp_path / "c.yaml")]),
        "surrogate fit": lambda: run(
            surrogate, ["fit", str(SYSTEM1), "--data", str(path), "--out", str(tmp_path / "s.pt"), "--epochs", "1"]
        ),
    }


@pytest.mark.parametrize("what, edit, says", DATASETS, ids=[d[0] for d in DATASETS])
def test_a_wrong_dataset_is_one_line_from_every_command_that_reads_one(what, edit, says, tmp_path, capsys):
    data = good_dataset()
    edit(data)
    path = tmp_path / "data.npz"
    np.savez(path, **data)
    each_says_in_one_line(dataset_commands(path, tmp_path), what, says, path, capsys)
    assert not (tmp_path / "c.yaml").exists() and not (tmp_path / "s.pt").exists()


SPECS = [
    ("an unknown group", lambda s: s.update(posez={}), "unknown group"),
    ("a negative width", lambda s: s["poses"].update(tilt=-1), "finite width"),
    ("a width as text", lambda s: s["poses"].update(tilt="wide"), "tilt"),
    ("noise of three numbers", lambda s: s["readout"].update(noise=[0.1, 0.1, 0.1]), "4 finite"),
    ("an infinite noise", lambda s: s["readout"].update(noise=[0.1, 0.1, float("inf"), 0.1]), "4 finite"),
    ("a list for the document", lambda s: s.clear(), "spec"),
]


def spec_commands(path, tmp_path):
    from rl.benchmark import main as benchmark
    from rl.train import main as train

    return {
        "rl.benchmark --perturb": lambda: run(
            benchmark,
            [
                "--beamline",
                str(SYSTEM1),
                "--perturb",
                str(path),
                "--methods",
                "NM",
                "--quick",
                "--out",
                str(tmp_path / "b"),
            ],
        ),
        "rl.train --randomize": lambda: run(
            train,
            [
                "--beamline",
                str(SYSTEM1),
                "--randomize",
                str(path),
                "--total-steps",
                "32",
                "--run-dir",
                str(tmp_path / "r"),
            ],
        ),
    }


@pytest.mark.parametrize("what, edit, says", SPECS, ids=[s[0] for s in SPECS])
def test_a_wrong_randomisation_spec_is_one_line_from_every_command_that_reads_one(what, edit, says, tmp_path, capsys):
    spec = yaml.safe_load(SPEC.read_text())
    edit(spec)
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec if spec else [1, 2]))
    each_says_in_one_line(spec_commands(path, tmp_path), what, says, path, capsys)
    assert not (tmp_path / "r").exists()  # no run folder made for a spec that cannot be used


def test_no_command_writes_over_a_file_it_reads_even_with_overwrite(tmp_path, capsys):
    import shutil

    from optics_twin.calibrate.__main__ import main as calibrate

    copy = tmp_path / "mine_calibrated.yaml"
    shutil.copy(CALIBRATED, copy)
    before = copy.read_bytes()
    data = str(REPO / "data" / "reference" / "system1_zemax.npz")
    code = run(calibrate, ["size-readout", str(copy), "--data", data, "--out", str(copy), "--overwrite"])
    assert code == 2 and "is a file this command reads" in capsys.readouterr().err
    assert copy.read_bytes() == before
