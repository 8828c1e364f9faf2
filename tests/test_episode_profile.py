"""The episode profile splits WMAE correctly and its first row is the pairs' own starting error."""

import numpy as np

from benchmarks.episode_profile import error_parts, main, profile
from optics_twin.backends import make_backend
from rl.checkpoints import load_agent
from rl.env import AlignmentTask, wmae
from tests.conftest import REPO

AGENT = REPO / "checkpoints" / "agents" / "system1_paper_recipe_attention.pt"


def test_the_parts_sum_to_the_wmae_and_weigh_the_sizes_by_beta():
    states = np.array([[[1.0, -1.0, 0.2, 0.1], [0.1, 0.0, 0.15, 0.1]]])
    target = np.array([[0.0, 0.0, 0.1, 0.1]])
    centre, size = error_parts(states, target, beta=2.0)
    assert np.allclose(centre, [[1.0, 0.05]]) and np.allclose(size, [[0.1, 0.05]])
    assert np.allclose(centre + size, wmae(states, target[:, None], 2.0))


def test_step_zero_is_the_starting_error_of_the_seeded_pairs(capsys):
    agent, saved = load_agent(AGENT)
    result = profile(agent, saved["config"], pairs=6, steps=3, seed=4)
    task = AlignmentTask(make_backend("raytrace", saved["config"]["beamline"]))
    _, states, targets = task.initial(np.random.default_rng(4), 6, None)
    assert np.allclose(result["total"][:, 0], wmae(states, targets))
    assert result["total"].shape == (6, 4) and np.isfinite(result["total"][~result["lost"]]).all()
    assert main([str(AGENT), "--pairs", "4", "--steps", "2"]) == 0
    assert "| 2 |" in capsys.readouterr().out


def test_targets_near_the_edge_are_those_in_the_sensors_outer_band():
    from benchmarks.episode_profile import near_edge

    targets = np.array([[0.0, 0.0, 0.1, 0.1], [9.0, 0.0, 0.1, 0.1], [-7.9, 4.1, 0.1, 0.1], [7.9, -3.9, 0.1, 0.1]])
    assert near_edge(targets, width=20.0, height=10.0).tolist() == [False, True, True, False]
    agent, saved = load_agent(AGENT)
    result = profile(agent, saved["config"], pairs=40, steps=2, seed=1)
    task = AlignmentTask(make_backend("raytrace", saved["config"]["beamline"]))
    targets = task.initial(np.random.default_rng(1), 40, None)[2]
    detector = task.backend.beamline.detector
    half = 0.8 * np.array([detector.width, detector.height]) / 2
    assert np.array_equal(result["near_edge"], (np.abs(targets[:, :2]) > half).any(1))
