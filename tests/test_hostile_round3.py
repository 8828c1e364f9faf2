"""Hostile inputs, round three: bombs refused before any traversal or allocation, resumes that fail write nothing."""

import io
import zipfile

import numpy as np
import pytest

import optics_twin
from optics_twin.errors import DataError, OpticsTwinError
from optics_twin.npz import load_arrays
from optics_twin.randomize import RandomizationSpec
from optics_twin.reference import load_dataset
from tests.conftest import REPO, committed, tiny_train_config

LAUGHS = (
    "a: &a ["
    + ", ".join(['"lol"'] * 9)
    + "]\n"
    + "".join(f"{b}: &{b} [" + ", ".join([f"*{a}"] * 9) + "]\n" for a, b in zip("abcdefgh", "bcdefghi", strict=True))
)


@pytest.mark.parametrize("reader", ["beamline", "randomisation spec", "gymnasium"])
def test_an_alias_bomb_is_refused_before_it_is_expanded(tmp_path, reader):
    path = tmp_path / "bomb.yaml"
    path.write_text(LAUGHS)  # 9**9 = 387 million strings once expanded, from 0.6 kB
    with pytest.raises(OpticsTwinError, match="alias"):
        if reader == "beamline":
            optics_twin.load(path)
        elif reader == "randomisation spec":
            RandomizationSpec.read(path)
        else:
            import gymnasium

            gymnasium.make("optics_twin/BeamlineAlign-v0", beamline=str(path))


def test_a_recursive_alias_is_refused(tmp_path):
    path = tmp_path / "loop.yaml"
    path.write_text("name: &x [1, *x]\n")
    with pytest.raises(OpticsTwinError, match="contains itself"):
        optics_twin.load(path)


def _npz_claiming(path, shape, dtype="<f8"):
    header = io.BytesIO()
    np.lib.format.write_array_header_2_0(header, {"descr": dtype, "fortran_order": False, "shape": shape})
    with zipfile.ZipFile(path, "w") as archive:
        for name in ("params", "state"):
            archive.writestr(f"{name}.npy", header.getvalue() + b"\0" * 64)


def test_an_npz_that_claims_terabytes_is_refused_from_its_header(tmp_path):
    path = tmp_path / "huge.npz"
    _npz_claiming(path, (10**9, 1200))
    assert path.stat().st_size < 2000
    with pytest.raises(DataError, match="claim"):
        load_arrays(path, ("params", "state"))
    with pytest.raises(OpticsTwinError, match="claim"):
        load_dataset(path, committed("system1"))
    _npz_claiming(path, (4, 4), dtype="|O")
    with pytest.raises(DataError, match="plain numbers"):
        load_arrays(path, ("params", "state"))


def test_a_dataset_with_nan_is_refused(tmp_path):
    path = tmp_path / "nan.npz"
    params, state = np.zeros((20, 12)), np.full((20, 4), 0.1)
    params[3, 2] = np.nan
    np.savez(path, params=params, state=state)
    with pytest.raises(OpticsTwinError, match="NaN"):
        load_dataset(path, committed("system1"))


@pytest.mark.slow
def test_a_resume_that_cannot_fit_writes_nothing_and_the_run_still_resumes(tmp_path, capsys):
    from rl.train import main, train

    run = tmp_path / "run"
    train(tiny_train_config(run))
    files = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    assert main(["--resume", str(run), "--hidden", "16", "--total-steps", "640"]) == 2
    assert "does not fit these options" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()} == files  # nothing rewritten
    assert main(["--resume", str(run), "--total-steps", "480"]) == 0


def test_names_are_printed_as_text_not_markup(tmp_path, capsys):
    from optics_twin.trace import main

    text = (REPO / "beamlines" / "system1.yaml").read_text().replace("name: system1", 'name: "[/bold]system1"', 1)
    path = tmp_path / "markup.yaml"
    path.write_text(text)
    assert main([str(path)]) == 0
    assert "[/bold]system1" in capsys.readouterr().out


def test_outputs_never_overwrite_an_input_a_shipped_file_or_a_file_of_another_kind(tmp_path, capsys):
    from optics_twin.surrogate import main as surrogate
    from rl.checkpoints import export_policy
    from rl.evaluate import main as evaluate
    from viz.layout import main as layout

    agent = REPO / "checkpoints" / "agents" / "system1_paper_recipe_attention.pt"
    before = agent.read_bytes()
    with pytest.raises(SystemExit):
        evaluate([str(agent), "--episodes", "2", "--out", str(agent)])  # a CSV over the checkpoint
    with pytest.raises(OpticsTwinError, match="being exported"):
        export_policy(agent, agent)
    assert agent.read_bytes() == before
    with pytest.raises(SystemExit):
        layout([str(REPO / "beamlines" / "system1.yaml"), "--png", str(tmp_path / "layout.json")])
    shipped = REPO / "checkpoints" / "surrogates" / "system1_twin.pt"
    with pytest.raises(SystemExit):
        surrogate(["fit", str(REPO / "beamlines" / "system1.yaml"), "--samples", "64", "--out", str(shipped)])
    assert "a file the repository ships" in capsys.readouterr().err


@pytest.mark.parametrize(
    "args, says",
    [
        (["--buffer-episodes", "10000000"], "GiB"),
        (["--hidden", "100000"], "must be in"),
        (["--num-envs", "0"], "must be in"),
        (["--sigma", "nan"], "finite"),
    ],
)
def test_training_sizes_are_bounded_before_anything_is_allocated(args, says, tmp_path, capsys):
    from rl.train import main

    try:
        code = main([*args, "--run-dir", str(tmp_path / "run")])
    except SystemExit as exit_:  # argparse's own range errors
        code = exit_.code
    assert code == 2 and says in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    "change, says",
    [({"num_envs": 0}, "num_envs"), ({"ddpg": {"sigma": float("nan")}}, "sigma"), ({"nope": 1}, "unknown")],
)
def test_a_run_config_edited_by_hand_is_checked_on_resume(change, says, tmp_path, capsys):
    import json

    from rl.train import TrainConfig, main

    run = tmp_path / "run"
    run.mkdir()
    config = json.loads(json.dumps(__import__("dataclasses").asdict(TrainConfig())))
    for key, value in change.items():
        config[key] = {**config[key], **value} if isinstance(value, dict) else value
    (run / "config.json").write_text(json.dumps(config))
    assert main(["--resume", str(run)]) == 2
    assert says in capsys.readouterr().err


class _Payload:
    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        import os

        return (os.system, (f"touch {self.marker}",))


def test_upgrade_reads_old_files_weights_only_and_never_runs_a_payload(tmp_path, capsys):
    import torch

    from optics_twin.checkpoint_io import main as checkpoint_io
    from optics_twin.checkpoint_io import read_checkpoint

    old = tmp_path / "old.pt"
    rng_state = np.random.default_rng(0).bit_generator.state
    legacy = {"format": "optics-twin-agent/1", "weights": np.arange(6.0), "best": np.float64(0.5), "rng": rng_state}
    torch.save(legacy, old)
    assert checkpoint_io(["upgrade", str(old), str(tmp_path / "new.pt")]) == 0
    upgraded = read_checkpoint(tmp_path / "new.pt", "optics-twin-agent/2", "agent")
    assert float(upgraded["best"]) == 0.5

    marker = tmp_path / "ran"
    evil = tmp_path / "evil.pt"
    torch.save({"format": "optics-twin-agent/1", "x": _Payload(marker)}, evil)
    assert checkpoint_io(["upgrade", str(evil), str(tmp_path / "out.pt")]) == 2
    assert "nothing run" in capsys.readouterr().err
    assert not marker.exists() and not (tmp_path / "out.pt").exists()


def test_a_target_off_the_sensor_or_a_start_outside_the_ranges_is_refused():
    import gymnasium

    env = gymnasium.make("optics_twin/BeamlineAlign-v0", beamline=str(REPO / "beamlines" / "system1.yaml"))
    with pytest.raises(ValueError, match="off the sensor"):
        env.reset(options={"target_state": [9.0, 0.0, 0.1, 0.1]})
    with pytest.raises(ValueError, match="outside the DOF ranges"):
        env.reset(options={"initial_dofs": [5.0] + [0.0] * 11})
    env.reset(seed=0, options={"target_state": [0.5, -0.3, 0.12, 0.11]})  # on the sensor: fine


def test_complex_numbers_in_a_checkpoint_are_refused(tmp_path):
    import torch

    from optics_twin.checkpoint_io import read_checkpoint, save_checkpoint

    path = tmp_path / "c.pt"
    save_checkpoint(path, {"format": "optics-twin-agent/2", "w": torch.tensor([1 + 0j, complex("inf")])})
    with pytest.raises(OpticsTwinError, match="complex"):
        read_checkpoint(path, "optics-twin-agent/2", "agent")


def test_quick_transfer_fits_never_replace_the_shipped_ones(monkeypatch, capsys):
    from rl.transfer import main

    monkeypatch.chdir(REPO)
    shipped = REPO / "checkpoints" / "surrogates" / "system1_machine.pt"
    before = shipped.read_bytes()
    assert main(["prepare", "--quick"]) == 2
    assert "would replace" in capsys.readouterr().err and shipped.read_bytes() == before


def test_a_run_folder_is_locked_while_a_trainer_uses_it(tmp_path, capsys):
    import os
    import socket
    import subprocess
    import sys

    from rl.run_folder import RunLock
    from rl.train import main

    run = tmp_path / "run"
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        run.mkdir()
        (run / "run.lock").write_text(f"{holder.pid} {socket.gethostname()}\n")
        assert main(["--run-dir", str(run), "--total-steps", "32", "--overwrite"]) == 2
        assert f"another rl.train (pid {holder.pid})" in capsys.readouterr().err
    finally:
        holder.kill()
        holder.wait()
    with RunLock(run):  # the holder is gone: a stale lock is taken over
        assert (run / "run.lock").read_text().split()[0] == str(os.getpid())
    assert "taking it over" in capsys.readouterr().err and not (run / "run.lock").exists()


def test_sensitivity_traces_with_the_rays_and_seed_it_is_given():
    from optics_twin.trace import sensitivity

    beamline = committed("system1")
    full, few = sensitivity(beamline, {}), sensitivity(beamline, {}, n_rays=64, seed=3)
    assert few == sensitivity(beamline, {}, n_rays=64, seed=3)  # same seed, same numbers
    assert few["m1.tilt_y"]["a"] != full["m1.tilt_y"]["a"]  # the sizes depend on the rays
    assert few["m1.tilt_y"]["cx"] == pytest.approx(full["m1.tilt_y"]["cx"], rel=1e-2)  # the centre hardly


def test_surrogate_report_scores_the_network_now_and_refuses_one_that_predicts_inf(tmp_path, capsys):
    import torch

    from optics_twin.checkpoint_io import read_checkpoint, save_checkpoint
    from optics_twin.surrogate import FORMAT
    from optics_twin.surrogate import main as surrogate

    shipped = read_checkpoint(REPO / "checkpoints" / "surrogates" / "system1_twin.pt", FORMAT, "surrogate")
    claims = dict(shipped, report={**shipped["report"], "wmae_mean": 0.0})  # a file that claims a perfect fit
    save_checkpoint(tmp_path / "claims.pt", claims)
    assert surrogate(["report", str(tmp_path / "claims.pt")]) == 0
    assert "mean WMAE error (mm): 0.00404" in capsys.readouterr().out  # scored now, not read from the file
    broken = dict(shipped, state_std=torch.full((4,), 1e38, dtype=torch.float64))
    save_checkpoint(tmp_path / "inf.pt", broken)
    assert surrogate(["report", str(tmp_path / "inf.pt")]) == 2
    assert "NaN or inf" in capsys.readouterr().err


@pytest.mark.parametrize(
    "edit, says",
    [
        ("motor_zero", "calibration.motor_zero.m1.x"),
        ("split", "calibration.split.holdout"),
        ("rows", "calibration.split.rows"),
        ("rows past the end", "calibration.split.rows"),
    ],
)
def test_a_hand_edited_calibration_block_is_one_line(edit, says, tmp_path, capsys):
    import yaml

    from optics_twin.calibrate.__main__ import main

    raw = yaml.safe_load((REPO / "beamlines" / "system1_calibrated.yaml").read_text())
    if edit == "motor_zero":
        raw["calibration"]["motor_zero"] = {d: "zero" for d in committed("system1").dof_names}
    elif edit == "split":
        raw["calibration"]["split"]["holdout"] = "ten percent"
    else:
        raw["calibration"]["split"]["rows"] = [100, 10**6] if edit == "rows past the end" else [100, "end"]
    path = tmp_path / "edited.yaml"
    path.write_text(yaml.safe_dump(raw))
    code = main(["report", str(path), "--data", str(REPO / "data" / "reference" / "system1_zemax.npz")])
    assert code == 2 and says in capsys.readouterr().err


def test_a_full_disk_leaves_the_previous_results_whole_and_says_so(tmp_path):
    previous = tmp_path / "episodes.csv"
    previous.write_text("previous,results\n")
    agent = REPO / "checkpoints" / "agents" / "system1_agent.pt"
    done = with_3_kb_of_disk_left(
        "rl.evaluate", [str(agent), "--episodes", "300", "--out", str(previous), "--overwrite"]
    )
    assert done.returncode == 2 and "nothing written" in done.stderr, done.stderr[-500:]
    assert previous.read_text() == "previous,results\n"
    assert [p.name for p in tmp_path.iterdir()] == ["episodes.csv"]  # no temporary file left behind


@pytest.mark.slow
def test_a_kill_between_the_buffer_and_the_checkpoint_is_recognised_on_resume(tmp_path, capsys):
    import shutil

    from rl.train import main, train

    run = tmp_path / "run"
    train(tiny_train_config(run))
    old_buffer = tmp_path / "buffer_then.npz"
    shutil.copy(run / "buffer.npz", old_buffer)
    assert main(["--resume", str(run), "--total-steps", "480"]) == 0  # a later save: new buffer and last.pt
    shutil.copy(old_buffer, run / "buffer.npz")  # as if killed after writing an (older) buffer only
    assert main(["--resume", str(run), "--total-steps", "640"]) == 2
    assert "from different saves" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize(
    "edit, says",
    [
        (lambda b: b.update(size=np.array(10**9)), "do not fit a capacity"),
        (lambda b: b.update(position=np.array(-1)), "do not fit a capacity"),
        (lambda b: b.update(size=np.array(1.5)), "not an integer"),
        (lambda b: b["states"].__setitem__((0, 0, 0), np.nan), "NaN or inf"),
        (lambda b: b.update(lengths=b["lengths"] * 0 + 10**6), "episode lengths outside"),
        (lambda b: b.update(actions=b["actions"][:, :, :3]), "has shape"),
        (lambda b: b.update(pair_id=np.array([1.0, 2.0])), "not a short string"),
        (lambda b: b.pop("lost"), "no array 'lost'"),
    ],
)
def test_a_crafted_replay_buffer_is_refused_on_resume_in_one_line(edit, says, tmp_path, capsys):
    """buffer.npz is read through the bounded .npz reader and checked field by field against the buffer the
    run's options make (a size beyond the capacity was accepted and broke sampling later)."""
    from rl.train import main, train

    run = tmp_path / "run"
    train(tiny_train_config(run))
    with np.load(run / "buffer.npz", allow_pickle=False) as stored:
        buffer = {k: np.array(stored[k]) for k in stored.files}
    edit(buffer)
    np.savez(run / "buffer.npz", **buffer)
    capsys.readouterr()
    assert main(["--resume", str(run), "--total-steps", "480"]) == 2
    err = capsys.readouterr().err
    assert says in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.slow
def test_kill_9_during_checkpoint_saves_leaves_a_checkpoint_that_loads(tmp_path):
    """A process saving a 40 MB checkpoint over and over is killed with SIGKILL mid-save, several times: each
    time the file at the path is a whole checkpoint (the previous or the new one) that passes every check."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from optics_twin.checkpoint_io import read_checkpoint

    path = tmp_path / "state.pt"
    script = (
        "import sys, torch\n"
        "from optics_twin.checkpoint_io import save_checkpoint\n"
        "n = 0\n"
        "while True:\n"
        "    n += 1\n"
        "    payload = {'format': 'optics-twin-test/1', 'n': n, 'w': torch.full((10**7,), float(n))}\n"
        "    save_checkpoint(sys.argv[1], payload)\n"
        "    print(n, flush=True)\n"
    )
    for delay in (0.05, 0.2, 0.35):
        process = subprocess.Popen(
            [sys.executable, "-c", script, str(path)], stdout=subprocess.PIPE, cwd=REPO, text=True
        )
        process.stdout.readline()  # one save is complete
        time.sleep(delay)  # then kill it at some point of a later save
        os.kill(process.pid, signal.SIGKILL)
        process.wait(timeout=60)
        saved = read_checkpoint(path, "optics-twin-test/1", "test")
        assert saved["n"] >= 1 and bool((saved["w"] == float(saved["n"])).all())
    leftovers = [p.name for p in tmp_path.iterdir() if p.name != "state.pt"]
    assert all(name.startswith(".state.pt.") and name.endswith(".tmp") for name in leftovers)  # never the path


@pytest.mark.slow
def test_a_full_disk_during_a_benchmarks_results_is_one_line_and_cuts_no_file_short(tmp_path):
    """rl.benchmark writes its table, plot and command atomically: with 3 kB of disk left, some are written
    whole, the rest not at all, and the failure is one line (it was an OSError traceback after a cut file)."""
    out = tmp_path / "bench"
    done = with_3_kb_of_disk_left("rl.benchmark", ["--methods", "NM", "--quick", "--out", str(out)])
    assert done.returncode == 2 and "cannot write the results" in done.stderr, done.stderr[-800:]
    assert "Traceback" not in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr[-800:]
    written = {p.name: p.read_bytes() for p in out.iterdir()}
    assert not [name for name in written if name.endswith(".tmp")]  # no temporary file left behind
    if "coverage.png" in written:
        assert written["coverage.png"].endswith(b"IEND\xaeB`\x82")  # a whole PNG


@pytest.mark.slow
@pytest.mark.parametrize(
    "content, says",
    [
        (b"step,kind\n" + b"1," + b"x" * 200_000 + b"\n", "not a metrics table"),
        (b"\xff\xfe\x00garbage", "not a metrics"),
    ],
)
def test_a_damaged_metrics_table_is_refused_on_resume_before_anything_is_written(content, says, tmp_path, capsys):
    from rl.train import main, train

    run = tmp_path / "run"
    train(tiny_train_config(run))
    (run / "metrics.csv").write_bytes(content)
    files = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    capsys.readouterr()
    assert main(["--resume", str(run), "--total-steps", "480"]) == 2
    err = capsys.readouterr().err
    assert says in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()} == files


def with_3_kb_of_disk_left(module: str, args: list[str]):
    """Run ``module``'s main in a subprocess that may write at most 3 kB per file (as if the disk were full)."""
    import os
    import subprocess
    import sys

    script = (
        "import importlib, resource, signal, sys\n"
        "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"  # a write past the limit fails with EFBIG instead
        f"main = importlib.import_module({module!r}).main\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (3000, 3000))\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, "-c", script, *args], cwd=REPO, env=env, capture_output=True, text=True, timeout=600
    )
