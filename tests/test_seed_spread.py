"""The seed spread scores each checkpoint as rl.evaluate does, and its spread is the sample std."""

import json
from pathlib import Path

import numpy as np
import pytest

from benchmarks.seed_spread import main, spread
from rl.evaluate import main as evaluate_main
from tests.conftest import REPO

AGENTS = REPO / "checkpoints" / "agents"


def test_each_checkpoint_scores_as_rl_evaluate_scores_it(capsys, tmp_path):
    from rl.evaluate import score_checkpoints as evaluate

    paths = [str(AGENTS / "system1_paper_recipe_attention.pt"), str(AGENTS / "system1_agent.pt")]
    rows, system = evaluate(paths, [3], pairs=12, max_steps=4)
    assert system == "system1" and len(rows) == 2
    for row, path in zip(rows, paths, strict=True):
        for eps in (0.1, 0.05):
            args = [path, "--episodes", "12", "--epsilon", str(eps), "--max-steps", "4", "--seed", "3", "--json"]
            out = tmp_path / f"{Path(path).stem}_{eps}.csv"  # one file per cell: an existing one needs --overwrite
            assert evaluate_main([*args, "--out", str(out)]) == 0
            expected = json.loads(capsys.readouterr().out)
            assert np.isclose(row[f"coverage_{eps}"], expected["coverage"])
            assert np.isclose(row[f"avg_k_{eps}"], expected["avg_k"])
            assert np.isclose(row[f"beam_lost_{eps}"], expected["beam_lost"])


def test_spread_is_the_mean_and_sample_std():
    assert spread([0.9, 0.8, 0.7]) == "0.800 ± 0.100" and spread([0.5]) == "0.500"


def test_the_table_and_a_mixed_set_of_beamlines(capsys):
    system1 = str(AGENTS / "system1_paper_recipe_attention.pt")
    assert main([system1, system1, "--pairs", "4", "--pair-seeds", "0", "--max-steps", "10"]) == 0
    out = capsys.readouterr().out
    assert "mean ± sample std, 2 checkpoints" in out and "paper, Table 1 (OURS)" in out
    assert main([system1, "--pairs", "4", "--pair-seeds", "0", "--max-steps", "10"]) == 0
    assert "mean ± sample std" not in capsys.readouterr().out
    assert main([system1, str(AGENTS / "system2_agent.pt"), "--pairs", "4"]) == 2
    assert "different beamlines" in capsys.readouterr().err


def test_the_guard_vets_every_policy_move(capsys, tmp_path):
    import yaml

    from rl.evaluate import score_checkpoints as evaluate

    path = str(AGENTS / "system1_paper_recipe_attention.pt")
    beamline = yaml.safe_load((REPO / "beamlines" / "system1.yaml").read_text())
    beamline["detector"].update(width=0.5, height=0.5)  # a guard that believes the sensor is 0.5 mm wide
    narrow = tmp_path / "narrow_camera.yaml"
    narrow.write_text(yaml.safe_dump(beamline))
    alone, _ = evaluate([path], [0], pairs=40, max_steps=10)
    same, _ = evaluate([path], [0], pairs=40, max_steps=10, guard=str(REPO / "beamlines" / "system1.yaml"))
    held, _ = evaluate([path], [0], pairs=40, max_steps=10, guard=str(narrow))
    assert alone[0]["coverage_0.1"] > 0.8 and same[0]["coverage_0.1"] >= alone[0]["coverage_0.1"] - 0.05
    assert held[0]["coverage_0.1"] < 0.5 * alone[0]["coverage_0.1"]  # it holds back moves off its small sensor
    assert main([path, "--pairs", "4", "--pair-seeds", "0", "--guard", str(narrow)]) == 0
    assert f"behind a sensor guard with {narrow} as its model" in capsys.readouterr().out
    assert main([path, "--pairs", "4", "--pair-seeds", "0", "--guard", str(narrow), "--guard-fallback"]) == 0
    assert "falling back on the model-based aligner" in capsys.readouterr().out
    assert main([path, "--pairs", "4", "--guard-fallback"]) == 2
    assert "--guard-fallback needs --guard" in capsys.readouterr().err


@pytest.mark.slow
def test_the_scores_on_two_ray_workers_are_the_serial_ones():
    pytest.importorskip("ray")
    from rl.evaluate import score_checkpoints

    paths = [str(AGENTS / "system1_paper_recipe_attention.pt"), str(AGENTS / "system1_agent.pt")]
    serial = score_checkpoints(paths, [3, 4], pairs=10, max_steps=4)
    assert score_checkpoints(paths, [3, 4], pairs=10, max_steps=4, workers=2) == serial
