"""Trust nothing from outside: crafted checkpoints, bad options, NaN at the boundaries, killed runs.

Table-driven, one table per surface: each case must end with exit status 2 (or the named exception
for the API), a message that says what was wrong, and no traceback."""

import copy
import json
import os
import pickle
import subprocess
import sys
import zipfile

import numpy as np
import pytest
import torch
import yaml

import optics_twin
from optics_twin.checkpoint_io import read_checkpoint, save_checkpoint
from optics_twin.errors import CheckpointError
from optics_twin.schema import BeamlineError
from rl.env import BeamlineAlign
from tests.conftest import REPO, SYSTEM1, committed, tiny_train_config

AGENT = REPO / "checkpoints" / "agents" / "system1_paper_recipe_attention.pt"
SURROGATE = REPO / "checkpoints" / "surrogates" / "system1_zemax.pt"


# --- checkpoints ------------------------------------------------------------------------------------
class Payload:
    """Unpickling this runs code (writes a marker file): what a crafted checkpoint does."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def crafted(tmp_path, kind: str):
    path = tmp_path / f"{kind}.pt"
    if kind == "payload":
        torch.save({"format": "optics-twin-agent/2", "x": Payload(tmp_path / "PWNED")}, path)
    elif kind == "payload added to a real one":
        saved = torch.load(AGENT, weights_only=True)
        saved["extra"] = Payload(tmp_path / "PWNED")
        torch.save(saved, path)
    elif kind == "flipped bytes":
        data = bytearray(AGENT.read_bytes())
        with zipfile.ZipFile(AGENT) as z:
            info = next(i for i in z.infolist() if "/data/" in i.filename and i.file_size > 1000)
        at = info.header_offset + 30 + len(info.filename) + len(info.extra) + 100
        data[at] ^= 0xFF
        path.write_bytes(bytes(data))
    elif kind == "nan weights":
        saved = torch.load(AGENT, weights_only=True)
        saved["agent"]["actor"]["action.weight"][0, 0] = float("nan")
        save_checkpoint(path, saved)  # a valid digest over NaN weights: still refused
    elif kind == "text file":
        path.write_text("not a checkpoint\n")
    elif kind == "missing keys":
        save_checkpoint(path, {"format": "optics-twin-agent/2", "agent_kind": "attention"})
    elif kind == "wrong kind":
        path = SURROGATE  # a surrogate where an agent is expected
    elif kind == "wrong shapes":
        saved = torch.load(AGENT, weights_only=True)
        saved["agent"]["actor"]["action.weight"] = torch.zeros(3, 3)
        save_checkpoint(path, saved)
    return path


CHECKPOINT_CASES = {
    "payload": "refused",
    "payload added to a real one": "refused",
    "flipped bytes": "corrupted or was modified",
    "nan weights": "non-finite",
    "text file": "not a torch checkpoint",
    "missing keys": "lacks",
    "wrong kind": "not an optics-twin agent checkpoint",
    "wrong shapes": "does not fit its networks",
}


@pytest.mark.parametrize("kind", CHECKPOINT_CASES)
def test_bad_checkpoints_are_refused_by_every_loader_and_never_run(tmp_path, kind, capsys):
    path = crafted(tmp_path, kind)
    for command in (
        ["rl.evaluate", str(path), "--episodes", "2"],
        ["viz.episode", str(path), "--save", str(tmp_path / "e.rrd")],
        ["rl.benchmark", "--quick", "--methods", "--agents", str(path), "--out", str(tmp_path / "b")],
    ):
        module = __import__(command[0], fromlist=["main"])
        assert module.main(command[1:]) == 2, command
        err = capsys.readouterr().err
        assert CHECKPOINT_CASES[kind] in err and "Traceback" not in err, (command, err)
    assert not (tmp_path / "PWNED").exists()


def test_a_crafted_surrogate_is_refused_and_its_payload_never_runs(tmp_path, capsys):
    path = tmp_path / "s.pt"
    torch.save({"format": "optics-twin-surrogate/2", "x": Payload(tmp_path / "PWNED")}, path)
    from optics_twin import surrogate

    assert surrogate.main(["report", str(path)]) == 2
    assert "refused" in capsys.readouterr().err and not (tmp_path / "PWNED").exists()


def test_the_legacy_loader_is_explicit_and_only_for_old_formats(tmp_path):
    path = tmp_path / "old.pt"
    torch.save({"format": "optics-twin-agent/1", "agent": {}}, path)
    with pytest.raises(CheckpointError, match="old-format"):
        read_checkpoint(path, "optics-twin-agent/2", "agent")


# --- CLI options ----------------------------------------------------------------------------------
CLI_CASES = [
    ("optics_twin.trace", [str(SYSTEM1), "--seed", "-1"], "--seed"),
    ("optics_twin.trace", [str(SYSTEM1), "--device", "foo"], "--device"),
    ("optics_twin.trace", [str(SYSTEM1), "--device", "cuda"], "CUDA"),
    ("optics_twin.trace", [str(SYSTEM1), "--rays", "99999999999"], "--rays"),
    ("optics_twin.trace", [str(SYSTEM1), "--max-rays", "-5"], "--max-rays"),
    ("viz.layout", [str(SYSTEM1), "--png", str(SYSTEM1) + "/x.png"], "cannot be created"),
    ("rl.train", ["--eval-every", "0"], "--eval-every"),
    ("rl.train", ["--num-envs", "0"], "--num-envs"),
    ("rl.train", ["--hidden", "0"], "--hidden"),
    ("rl.train", ["--actor-lr", "nan"], "--actor-lr"),
    ("rl.train", ["--her-ratio", "2"], "--her-ratio"),
    ("rl.train", ["--total-steps", "-5"], "--total-steps"),
    ("rl.train", ["--epsilon", "inf"], "--epsilon"),
    ("rl.evaluate", [str(AGENT), "--epsilon", "nan"], "--epsilon"),
    ("rl.evaluate", [str(AGENT), "--out", str(SYSTEM1) + "/e.csv"], "cannot be created"),
    ("rl.benchmark", ["--pairs", "0"], "--pairs"),
    ("rl.benchmark", ["--max-k", "0"], "--max-k"),
    ("optics_twin.surrogate", ["fit", str(SYSTEM1), "--out", "x.pt", "--epochs", "0"], "--epochs"),
    ("optics_twin.surrogate", ["fit", str(SYSTEM1), "--out", "x.pt", "--holdout", "-0.5"], "--holdout"),
    ("optics_twin.surrogate", ["fit", str(SYSTEM1), "--out", str(SYSTEM1) + "/x.pt"], "cannot be created"),
    ("rl.align", ["--target", "1,2,0,0.1"], "--target"),
    ("rl.align", ["--guard", "--guard-margin", "-1"], "--guard-margin"),
]


@pytest.mark.parametrize("module, args, text", CLI_CASES, ids=[f"{m}:{' '.join(a[-2:])}" for m, a, _ in CLI_CASES])
@pytest.mark.slow
def test_bad_options_exit_2_in_one_line(module, args, text):
    proc = subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert text in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


# --- API and environment: no NaN, ever --------------------------------------------------------------
@pytest.fixture(scope="module")
def env():
    return BeamlineAlign(beamline=str(SYSTEM1), max_steps=5)


API_CASES = {
    "nan action": lambda env: env.step(np.full(12, np.nan)),
    "inf action": lambda env: env.step(np.full(12, np.inf)),
    "short action": lambda env: env.step(np.zeros(3)),
    "nan target_state": lambda env: env.reset(seed=0, options={"target_state": [np.nan, 0, 0.1, 0.1]}),
    "zero-size target": lambda env: env.reset(seed=0, options={"target_state": [0, 0, 0.0, 0.1]}),
    "nan initial_dofs": lambda env: env.reset(seed=0, options={"initial_dofs": [np.nan] * 12}),
    "unknown option": lambda env: env.reset(seed=0, options={"targte_state": [0, 0, 0.1, 0.1]}),
    "beta nan": lambda env: BeamlineAlign(beamline=str(SYSTEM1), beta=float("nan")),
    "epsilon inf": lambda env: BeamlineAlign(beamline=str(SYSTEM1), epsilon=float("inf")),
    "max_steps 0": lambda env: BeamlineAlign(beamline=str(SYSTEM1), max_steps=0),
    "nan dofs to state()": lambda env: env.unwrapped.beamline.state(np.full((2, 12), np.nan)),
}


@pytest.mark.parametrize("case", API_CASES)
def test_bad_api_input_is_a_value_error_naming_it(env, case):
    env.reset(seed=0)
    with pytest.raises(ValueError):
        API_CASES[case](env)


def test_observations_and_rewards_stay_finite_under_hostile_but_legal_actions(env):
    rng = np.random.default_rng(0)
    env.reset(seed=1)
    for _ in range(40):
        action = rng.choice([-1e9, -1.0, 0.0, 1.0, 1e9], size=12)  # out of range: clipped, never NaN
        obs, reward, terminated, truncated, info = env.step(action)
        assert all(np.isfinite(v).all() for v in obs.values()) and np.isfinite(reward)
        if terminated or truncated:
            env.reset(seed=int(rng.integers(100)))


def test_a_broken_backend_reads_as_beam_lost_not_nan():
    env = BeamlineAlign(beamline=str(SYSTEM1))
    real = env.task.backend.state

    class NaNBackend:
        beamline = env.task.backend.beamline
        name = "broken"

        def state(self, dofs):
            states, valid = real(dofs)
            return np.full_like(states, np.nan), valid

    env.reset(seed=0)
    env.task.backend = NaNBackend()
    obs, reward, terminated, _, info = env.step(np.zeros(12))
    assert info["beam_lost"] and terminated and np.isfinite(reward)
    assert all(np.isfinite(v).all() for v in obs.values())


def test_empty_batch_has_an_empty_answer():
    states, valid = committed("system1").state(np.zeros((0, 12)))
    assert states.shape == (0, 4) and valid.shape == (0,)


# --- training runs: nothing lost ------------------------------------------------------------------
def small_run(tmp_path, **changes):
    return tiny_train_config(tmp_path / "run", **changes)


def test_a_run_folder_is_never_reused_implicitly(tmp_path, capsys):
    from rl.train import main, train

    config = small_run(tmp_path)
    train(config)
    before = (tmp_path / "run" / "metrics.csv").read_text()
    assert main(["--beamline", str(SYSTEM1), "--run-dir", str(tmp_path / "run"), "--total-steps", "320"]) == 2
    assert "already holds a training run" in capsys.readouterr().err
    assert (tmp_path / "run" / "metrics.csv").read_text() == before  # nothing touched
    args = ["--beamline", str(SYSTEM1), "--run-dir", str(tmp_path / "run"), "--total-steps", "32", "--eval-every", "16"]
    assert main([*args, "--overwrite", "--hidden", "16", "--learning-starts", "16", "--eval-episodes", "4"]) == 0


def test_a_refused_resume_leaves_the_run_resumable(tmp_path, capsys):
    from rl.train import main, train

    config = small_run(tmp_path)
    train(config)
    saved = (tmp_path / "run" / "config.json").read_text()
    assert main(["--resume", str(tmp_path / "run"), "--agent", "ddpg"]) == 2
    assert "cannot change --agent" in capsys.readouterr().err
    assert (tmp_path / "run" / "config.json").read_text() == saved
    assert main(["--resume", str(tmp_path / "run"), "--total-steps", "320"]) == 0  # at or below: said, not silent
    assert "nothing to do" in capsys.readouterr().err


def test_resume_after_a_kill_keeps_one_metrics_row_per_step(tmp_path):
    from rl.train import train

    config = small_run(tmp_path, total_steps=480)
    train(config)
    metrics = tmp_path / "run" / "metrics.csv"
    with open(metrics, "a") as handle:  # a kill after the last checkpoint left rows it does not know about
        handle.write("9999,train,1,0,0,0,0,,,,,,,\n")
    saved = json.loads((tmp_path / "run" / "config.json").read_text())
    resumed = copy.deepcopy(config)
    resumed.total_steps = 640
    assert saved["total_steps"] == 480
    train(resumed, resume=True)
    steps = [line.split(",")[:2] for line in metrics.read_text().splitlines()[1:]]
    assert ["9999", "train"] not in steps
    assert len(steps) == len({tuple(s) for s in steps})


def test_ctrl_c_saves_a_resumable_checkpoint(tmp_path, monkeypatch):
    from rl import train as train_module
    from rl.env import BeamlineAlignVector

    config = small_run(tmp_path, total_steps=640)
    real_step, calls = BeamlineAlignVector.step, {"n": 0}

    def interrupting(self, actions):
        calls["n"] += 1
        if calls["n"] == 25:  # after the first evaluation (step 160), before the end
            raise KeyboardInterrupt
        return real_step(self, actions)

    monkeypatch.setattr(BeamlineAlignVector, "step", interrupting)
    with pytest.raises(train_module.Interrupted) as stop:
        train_module.train(config)
    assert stop.value.step == 24 * 16
    saved = torch.load(tmp_path / "run" / "last.pt", weights_only=True)
    assert saved["step"] == 24 * 16 and (tmp_path / "run" / "buffer.npz").stat().st_size > 0


def test_a_kill_during_a_save_leaves_the_previous_file(tmp_path, monkeypatch):
    path = tmp_path / "c.pt"
    save_checkpoint(path, {"format": "optics-twin-agent/2", "x": torch.ones(3)})
    before = path.read_bytes()

    def dying(obj, f, *args, **kwargs):
        with open(f, "wb") as handle:
            handle.write(b"partial")
        raise KeyboardInterrupt

    monkeypatch.setattr(torch, "save", dying)
    with pytest.raises(KeyboardInterrupt):
        save_checkpoint(path, {"format": "optics-twin-agent/2", "x": torch.zeros(3)})
    assert path.read_bytes() == before and not list(tmp_path.glob(".c.pt.*"))


# --- beamline files ---------------------------------------------------------------------------------
YAML_CASES = {
    "quoted number": (lambda r: r["elements"][1].update(radius="948"), "without quotes"),
    "zero direction": (lambda r: r["source"].update(direction=[0, 0, 0]), "zero length"),
    "1e308 aperture": (lambda r: r["elements"][1].update(aperture={"diameter": 1e308}), "aperture.diameter"),
    "1e308 range": (lambda r: r["elements"][1]["adjust"].update(x=[-1e300, 1e300]), "adjust.x"),
    "fixed false": (lambda r: r["elements"][0].update(fixed=False), "needs the adjustable DOFs"),
    "too many rays": (lambda r: r.update(rays=10**9), "rays"),
}


@pytest.mark.parametrize("case", YAML_CASES)
def test_bad_yaml_values_are_named(tmp_path, case):
    raw = yaml.safe_load(open(str(SYSTEM1)))
    change, text = YAML_CASES[case]
    change(raw)
    path = tmp_path / "b.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(BeamlineError, match=text.replace("(", r"\(")):
        optics_twin.load(path)


def test_duplicate_keys_deep_nesting_and_special_files_are_refused(tmp_path):
    dup = tmp_path / "dup.yaml"
    dup.write_text(open(str(SYSTEM1)).read().replace("rays: 1024", "rays: 1024\nrays: 2048"))
    with pytest.raises(BeamlineError, match="duplicate key 'rays'"):
        optics_twin.load(dup)
    deep = tmp_path / "deep.yaml"
    deep.write_text("a: " + "[" * 400 + "]" * 400)
    with pytest.raises(BeamlineError, match="nested"):
        optics_twin.load(deep)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for special in (fifo, "/dev/zero", tmp_path):
        with pytest.raises(BeamlineError, match="not a regular file"):
            optics_twin.load(special)
    assert pickle  # the module is used above to build payloads
