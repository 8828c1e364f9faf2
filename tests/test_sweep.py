"""rl.sweep: a sweep file checked before any trial runs, trials as ordinary run folders, a resumed sweep that redoes
nothing finished, the per-recipe table over seeds, and the same figures on a local Ray as serially."""

import json
import shutil

import pytest
import yaml

from rl.sweep import main
from tests.conftest import REPO

TINY = {
    "name": "tiny",
    "base": {
        "beamline": str(REPO / "beamlines" / "system1.yaml"),
        "total_steps": 320,
        "num_envs": 16,
        "learning_starts": 160,
        "eval_every": 160,
        "eval_episodes": 8,
        "buffer_episodes": 200,
        "ddpg": {"hidden": 32},
    },
    "grid": {"her_ratio": [0.5, 0.8]},
    "seeds": [0],
    "evaluate": {"pairs": 12, "pair_seed": 3, "max_steps": 10},
}


def write_spec(tmp_path, **changes):
    spec = {**TINY, **changes}
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


@pytest.mark.parametrize(
    "changes, says",
    [
        ({"seeds": []}, "field seeds"),
        ({"vary": {"her_ratio": [0.5]}}, "field vary"),
        ({"grid": {"her_rate": [0.5]}}, "unknown field(s) her_rate"),
        ({"grid": {"her_ratio": [5.0]}}, "her_ratio"),
        ({"base": {**TINY["base"], "ddpg": {"hidden": 10**9}}}, "hidden"),
        ({"name": "../escape"}, "field name"),
    ],
)
def test_a_bad_sweep_file_is_one_line_before_any_trial_runs(changes, says, tmp_path, capsys):
    assert main([str(write_spec(tmp_path, **changes)), "--out", str(tmp_path / "out"), "--serial"]) == 2
    err = capsys.readouterr().err.strip()
    assert says in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "out").exists()


def trial_figures(out):
    return {p.parent.name: json.loads(p.read_text()) for p in sorted((out / "trials").glob("*/done.json"))}


@pytest.mark.slow
def test_a_serial_sweep_trains_every_trial_and_a_rerun_redoes_nothing(tmp_path, capsys):
    spec, out = write_spec(tmp_path), tmp_path / "out"
    assert main([str(spec), "--out", str(out), "--serial"]) == 0
    figures = trial_figures(out)
    assert set(figures) == {"her_ratio=0.5-seed0", "her_ratio=0.8-seed0"}
    for name in figures:  # each trial is an ordinary rl.train run folder
        assert {"config.json", "metrics.csv", "best.pt", "last.pt", "buffer.npz"} <= {
            p.name for p in (out / "trials" / name).iterdir()
        }
    table = (out / "table.md").read_text()
    assert "| her_ratio=0.5 | 1 |" in table and "±" not in table  # one seed: no spread
    assert (out / "curves.png").stat().st_size > 0
    stamps = {n: (out / "trials" / n / "last.pt").stat().st_mtime_ns for n in figures}
    capsys.readouterr()
    assert main([str(spec), "--out", str(out), "--serial"]) == 0
    assert "2 finished, 0 to run" in capsys.readouterr().out
    assert {n: (out / "trials" / n / "last.pt").stat().st_mtime_ns for n in figures} == stamps
    assert trial_figures(out) == figures


@pytest.mark.slow
def test_on_a_local_ray_the_trials_give_the_serial_figures_and_an_interrupted_sweep_resumes(tmp_path, capsys):
    pytest.importorskip("ray")
    spec = write_spec(tmp_path)
    serial, spread = tmp_path / "serial", tmp_path / "ray"
    assert main([str(spec), "--out", str(serial), "--serial"]) == 0
    assert main([str(spec), "--out", str(spread), "--cpus", "2"]) == 0
    drop_seconds = lambda figures: {n: {k: v for k, v in f.items() if k != "seconds"} for n, f in figures.items()}  # noqa: E731
    assert drop_seconds(trial_figures(spread)) == drop_seconds(trial_figures(serial))
    # as if killed after one trial's checkpoint but before its score: only that trial is taken up again
    (spread / "trials" / "her_ratio=0.8-seed0" / "done.json").unlink()
    shutil.rmtree(spread / "ray")
    capsys.readouterr()
    assert main([str(spec), "--out", str(spread), "--cpus", "2"]) == 0
    assert "1 finished, 1 to run" in capsys.readouterr().out
    assert drop_seconds(trial_figures(spread)) == drop_seconds(trial_figures(serial))


def test_the_example_sweep_file_plans_its_trials():
    from pathlib import Path

    from rl.sweep import plan, read_spec

    trials = plan(read_spec(str(REPO / "examples" / "sweep_system1.yaml")), Path("runs/sweeps/system1_her"))
    assert [t.name for t in trials][:2] == ["her_ratio=0.5-seed0", "her_ratio=0.5-seed1"] and len(trials) == 6


def test_a_trial_names_its_files_as_the_sweep_file_does(monkeypatch, tmp_path):
    """Relative to the sweep's working directory, as an rl.train run's: its checkpoints load from any checkout."""
    from rl.sweep import plan, read_spec, trial_config

    monkeypatch.chdir(REPO)
    spec = read_spec(str(write_spec(tmp_path, base={**TINY["base"], "beamline": "beamlines/system1.yaml"})))
    trial = plan(spec, tmp_path / "out")[0]
    assert trial_config(spec, trial.options, trial.seed, trial.run_dir).beamline == "beamlines/system1.yaml"


def test_a_trial_gets_rl_train_defaults_for_what_its_sweep_file_does_not_say(tmp_path):
    """A recipe is not an old run's record: no ddpg.clip_target in the file is rl.train's default (on)."""
    from rl.agents.ddpg import DDPGConfig
    from rl.sweep import plan, read_spec, trial_config
    from rl.train import config_from_dict

    spec = read_spec(str(write_spec(tmp_path, base={**TINY["base"], "ddpg": {"goal_error": True}})))
    trial = plan(spec, tmp_path / "out")[0]
    config = trial_config(spec, trial.options, trial.seed, trial.run_dir)
    assert config.ddpg.clip_target is DDPGConfig().clip_target is True and config.ddpg.goal_error
    said = write_spec(tmp_path, base={**TINY["base"], "ddpg": {"clip_target": False}})
    spec = read_spec(str(said))
    assert not trial_config(spec, trial.options, trial.seed, trial.run_dir).ddpg.clip_target
    recorded = {"beamline": TINY["base"]["beamline"], "ddpg": {"goal_error": True}}  # a run from before the clip
    assert not config_from_dict(recorded, "config.json").ddpg.clip_target


def test_a_recipe_with_no_finished_trial_says_so_instead_of_nan(tmp_path):
    from rl.sweep import plan, read_spec, summarise

    spec = read_spec(str(write_spec(tmp_path)))
    out = tmp_path / "out"
    out.mkdir()
    rows = summarise(spec, plan(spec, out), out)
    table = (out / "table.md").read_text()
    assert [r["seeds"] for r in rows] == [0, 0]
    assert "no trial finished yet" in table and "nan" not in table
