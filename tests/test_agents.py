"""The paper's agent: actor formulas, soft updates, HER relabelling, bootstrapping, checkpoints, and a
short seeded training run that must improve on the untrained policy."""

import json

import numpy as np
import pytest
import torch

from optics_twin.backends import make_backend
from optics_twin.errors import CheckpointError
from rl.agents import DDPG, DDPGConfig, HindsightBuffer
from rl.agents.ddpg import soft_update
from rl.agents.networks import AttentionActor, MLPActor, NoAttentionActor
from rl.env import AlignmentTask, BeamlineAlign
from rl.evaluate import evaluation_pairs
from tests.conftest import REPO, SYSTEM1, committed, tiny_train_config


def test_actor_shapes_and_attention_weights_sum_to_one():
    x = torch.randn(32, 8)
    actor = AttentionActor(8, 12, hidden=64)
    action, weights = actor(x)
    assert action.shape == weights.shape == (32, 12)
    assert torch.allclose(weights.sum(-1), torch.ones(32), atol=1e-6) and (weights >= 0).all()
    h = actor.body(x)
    assert torch.allclose(action, torch.softmax(actor.attention(h), -1) * torch.tanh(actor.action(h)))
    assert (action.abs().sum(-1) <= 1 + 1e-6).all()  # one unit of movement per step, shared out


def test_ablation_is_tanh_over_n_and_plain_ddpg_is_tanh():
    x = torch.randn(16, 8)
    ablation, plain = NoAttentionActor(8, 12, hidden=64), MLPActor(8, 12, hidden=64)
    a, w = ablation(x)
    assert w is None and torch.allclose(a, torch.tanh(ablation.action(ablation.body(x))) / 12)
    b, _ = plain(x)
    assert torch.allclose(b, torch.tanh(plain.action(plain.body(x))))


def test_soft_update_moves_targets_by_tau():
    source, target = torch.nn.Linear(3, 2), torch.nn.Linear(3, 2)
    before = target.weight.detach().clone()
    soft_update(target, source, tau=0.25)
    assert torch.allclose(target.weight, 0.75 * before + 0.25 * source.weight)


def buffer_with_one_episode(lost_last=False):
    env = BeamlineAlign(beamline=str(SYSTEM1))
    buffer = HindsightBuffer(10, max_steps=5, state_dim=4, n_actions=12, ratio=1.0)
    achieved = np.array([[0.0, 0.0, 0.1, 0.1], [0.5, 0.0, 0.1, 0.1], [1.0, 0.0, 0.1, 0.1], [1.5, 0.0, 0.1, 0.1]])
    if lost_last:
        achieved[-1] = 0.0
    desired = np.array([2.0, 2.0, 0.1, 0.1])
    actions = np.full((3, 12), 0.1)
    buffer.add_episode(achieved, achieved, desired, actions, np.array([False, False, lost_last]))
    return env, buffer, achieved, desired


def test_her_future_goals_come_from_later_steps_and_rewards_are_recomputed():
    env, buffer, achieved, desired = buffer_with_one_episode()
    batch = buffer.sample(500, np.random.default_rng(0), env.compute_reward, env.compute_terminated)
    assert batch["relabelled"].all()
    assert (batch["future"] > batch["steps"]).all() and (batch["future"] <= 3).all()
    assert np.allclose(batch["goals"], achieved[batch["future"]])
    next_achieved = achieved[batch["steps"] + 1]
    assert np.allclose(batch["rewards"], env.compute_reward(next_achieved, batch["goals"], None))
    # relabelled with the very next achieved goal, the transition reached its goal: terminated
    hit = batch["future"] == batch["steps"] + 1
    assert hit.any() and batch["terminated"][hit].all() and not batch["terminated"][~hit].any()


def test_her_keeps_original_goal_when_not_relabelling():
    env, buffer, achieved, desired = buffer_with_one_episode()
    buffer.ratio = 0.0
    batch = buffer.sample(100, np.random.default_rng(1), env.compute_reward, env.compute_terminated)
    assert not batch["relabelled"].any() and np.allclose(batch["goals"], desired)


def test_her_never_uses_the_lost_state_as_a_goal_and_keeps_the_penalty():
    env, buffer, achieved, _ = buffer_with_one_episode(lost_last=True)
    batch = buffer.sample(500, np.random.default_rng(2), env.compute_reward, env.compute_terminated)
    assert (batch["future"][batch["relabelled"]] <= 2).all()
    last = batch["steps"] == 2
    assert last.any() and not batch["relabelled"][last].any()
    assert np.allclose(batch["rewards"][last], env.task.lost_penalty) and batch["terminated"][last].all()


def test_bootstrap_stops_at_termination_but_not_at_truncation():
    agent = DDPG("attention", 8, 12, DDPGConfig(hidden=32, gamma=0.9))
    rng = np.random.default_rng(3)
    batch = {k: rng.normal(size=(2, 4)).astype(np.float32) for k in ("states", "goals", "next_states")}
    batch.update(
        actions=np.zeros((2, 12), np.float32),
        rewards=np.array([-1.0, -1.0], np.float32),
        terminated=np.array([True, False]),
    )  # row 1 is a truncated (time-limit) step: still bootstraps
    x = agent.normaliser(torch.as_tensor(np.concatenate([batch["next_states"], batch["goals"]], 1)))
    next_q = agent.target_critic(x, agent.target_actor(x)[0]).detach()
    expected = torch.tensor([-1.0, -1.0]) + 0.9 * torch.tensor([0.0, 1.0]) * next_q
    assert torch.allclose(agent.td_target(batch), expected, atol=1e-6)
    assert next_q.abs().min() > 0  # so that the test tells a bootstrapped row from a terminal one


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """A short seeded training run on system1 (about a minute on two cores)."""
    from rl.train import TrainConfig, train

    run_dir = tmp_path_factory.mktemp("run") / "att"
    changes = dict(agent="attention", seed=7, total_steps=4000, learning_starts=800, updates_per_step=0.25)
    config = tiny_train_config(run_dir, **changes, eval_every=4000, eval_episodes=100)
    config.buffer_episodes = TrainConfig.buffer_episodes
    config.ddpg.hidden = 128
    return train(config), config


@pytest.mark.slow
def test_short_training_run_improves_on_the_untrained_policy(short_run):
    from rl.checkpoints import load_agent
    from rl.env import AlignmentTask
    from rl.evaluate import evaluation_pairs, run_episodes

    run_dir, config = short_run
    trained, saved = load_agent(run_dir / "last.pt")
    untrained = DDPG("attention", 8, 12, DDPGConfig(hidden=128))
    torch.manual_seed(0)
    task = AlignmentTask(BeamlineAlign(beamline=str(SYSTEM1)).backend, max_steps=10)
    pairs = evaluation_pairs(task, 100, seed=99)  # not the pairs it was evaluated on while training
    # 4 000 steps bring the spot near the target, not yet reliably within 0.1 mm: coverage at 0.1 mm was 0.09 with
    # one thread and 0.15 with two (float sums in another order), at 0.2 mm 0.32 and 0.31, from 0.03 untrained
    before = run_episodes(untrained, task, pairs, 10, 0.2, False)
    after = run_episodes(trained, task, pairs, 10, 0.2, False)
    assert after.coverage > before.coverage + 0.2
    assert np.median(after.final_wmae) < 0.7 * np.median(before.final_wmae)


@pytest.mark.slow
def test_run_directory_has_metrics_curve_and_checkpoints(short_run):
    run_dir, _ = short_run
    for name in ("best.pt", "last.pt", "buffer.npz", "metrics.csv", "learning_curve.png", "config.json"):
        assert (run_dir / name).exists(), name
    assert any((run_dir / "tensorboard").iterdir())
    rows = (run_dir / "metrics.csv").read_text().splitlines()
    assert rows[0].startswith("step,kind") and any(",eval," in r for r in rows)


@pytest.mark.slow
def test_resume_continues_from_the_saved_state(short_run):
    from rl import checkpoints
    from rl.train import TrainConfig, train

    run_dir, config = short_run
    before = checkpoints.load(run_dir / "last.pt")
    resumed = TrainConfig(**{**config.__dict__, "total_steps": 4800})
    train(resumed, resume=True)
    after = checkpoints.load(run_dir / "last.pt")
    assert before["step"] >= 4000 and after["step"] >= 4800 and after["episodes"] > before["episodes"]
    assert after["buffer_size"] >= before["buffer_size"]
    # the optimiser state travelled: Adam's step count went on from where it was
    steps_before = before["agent"]["critic_optimiser"]["state"][0]["step"]
    steps_after = after["agent"]["critic_optimiser"]["state"][0]["step"]
    assert steps_after > steps_before


@pytest.mark.slow
def test_evaluate_cli_json_and_wrong_beamline(short_run, capsys, tmp_path):
    import json

    from rl.evaluate import main

    run_dir, _ = short_run
    out = tmp_path / "episodes.csv"
    args = [
        str(run_dir / "best.pt"),
        "--episodes",
        "20",
        "--epsilon",
        "0.1",
        "--max-steps",
        "10",
        "--seed",
        "0",
        "--json",
        "--out",
        str(out),
    ]
    assert main(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert set(summary) >= {"coverage", "avg_k", "episodes"} and summary["episodes"] == 20
    assert 0 <= summary["avg_k"] <= 10 and len(out.read_text().splitlines()) == 21
    other = tmp_path / "system1_changed.yaml"
    other.write_text((REPO / "beamlines" / "system1.yaml").read_text().replace("radius: 200.0", "radius: 201.0"))
    assert main([str(run_dir / "best.pt"), "--beamline", str(other), "--episodes", "5"]) == 2
    assert "the agent was made with" in capsys.readouterr().err


@pytest.mark.slow
def test_exported_policy_evaluates_like_the_full_checkpoint(short_run, tmp_path):
    from rl.checkpoints import export_policy, load_agent
    from rl.env import AlignmentTask
    from rl.evaluate import evaluation_pairs, run_episodes

    run_dir, _ = short_run
    slim_path = tmp_path / "policy.pt"
    slim = export_policy(run_dir / "best.pt", slim_path)
    assert set(slim["agent"]) == {"actor", "normaliser"} and slim["policy_only"]
    task = AlignmentTask(BeamlineAlign(beamline=str(SYSTEM1)).backend, max_steps=5)
    pairs = evaluation_pairs(task, 20, seed=5)
    full, _ = load_agent(run_dir / "best.pt")
    policy, _ = load_agent(slim_path)
    a = run_episodes(full, task, pairs, 5, 0.1, False)
    b = run_episodes(policy, task, pairs, 5, 0.1, False)
    assert np.array_equal(a.history, b.history)


def test_resume_of_a_missing_run_is_a_clear_error(tmp_path, capsys):
    from rl.train import main as train_main

    assert train_main(["--resume", str(tmp_path / "nothing-here")]) == 2
    error = capsys.readouterr().err
    assert "nothing-here" in error and "config.json" in error and "Traceback" not in error


def test_td_targets_are_clipped_at_the_largest_possible_return():
    """Rewards are never positive, so no return exceeds 0; a critic that overestimates (here: a bias of
    +10 on its output) gives targets above 0 unless they are clipped, and terminal steps stay r."""
    import copy
    import dataclasses

    clipped = DDPG("attention", 8, 3, DDPGConfig(hidden=16))
    with torch.no_grad():
        clipped.target_critic.q.bias.fill_(10.0)
    free = copy.deepcopy(clipped)
    free.config = dataclasses.replace(clipped.config, clip_target=False)
    rng = np.random.default_rng(0)
    batch = {
        "next_states": rng.normal(size=(32, 4)),
        "goals": rng.normal(size=(32, 4)),
        "rewards": -rng.uniform(0.0, 0.1, 32),
        "terminated": np.arange(32) % 4 == 0,
    }
    unclipped, target = free.td_target(batch).numpy(), clipped.td_target(batch).numpy()
    assert (unclipped[~batch["terminated"]] > 5).all()  # the overestimate
    assert np.array_equal(target, np.minimum(unclipped, 0.0))
    assert np.allclose(target[batch["terminated"]], batch["rewards"][batch["terminated"]], atol=1e-6)


def test_a_positive_lost_penalty_is_refused():
    from optics_twin.backends import RaytraceBackend
    from rl.env import AlignmentTask

    with pytest.raises(ValueError, match="lost_penalty must be <= 0"):
        AlignmentTask(RaytraceBackend(committed("system1")), lost_penalty=1.0)


def test_resuming_a_run_made_before_the_clip_keeps_it_off(tmp_path):
    from rl.train import parse_args

    run = tmp_path / "old"
    run.mkdir()
    config = {"beamline": str(SYSTEM1), "ddpg": {"hidden": 32}}
    (run / "config.json").write_text(json.dumps(config))
    parsed = parse_args(["--resume", str(run)])[0]
    assert parsed.ddpg.clip_target is False and parsed.ddpg.hidden == 32


def test_goal_error_input_is_the_goal_minus_the_spot_whatever_else_the_state_holds():
    """With ``goal_error`` the networks see ``s_e - spot`` and ``tanh((s_e - spot) / scale)`` after ``x``;
    the spot is the state's first four numbers even when motor positions follow it, and the error is
    recomputed from whatever goal is given (so HER's relabelled goals get their own error)."""
    rng = np.random.default_rng(1)
    spot, dofs, goal = rng.normal(size=(5, 4)), rng.uniform(-1, 1, (5, 12)), rng.normal(size=(5, 4))
    states = np.concatenate([spot, dofs], 1)
    agent = DDPG("attention", 20, 12, DDPGConfig(hidden=16, goal_error=True, goal_error_scale=0.25))
    x = agent.inputs(states, goal).numpy()
    error = goal - spot
    assert x.shape == (5, 28)
    assert np.allclose(x[:, :20], np.concatenate([states, goal], 1), atol=1e-6)
    assert np.allclose(x[:, 20:24], error, atol=1e-6)
    assert np.allclose(x[:, 24:], np.tanh(error / 0.25), atol=1e-6)
    assert agent.normaliser.mean.numel() == 28 and agent.in_dim == 20
    plain = DDPG("attention", 20, 12, DDPGConfig(hidden=16))
    assert np.array_equal(plain.inputs(states, goal).numpy(), np.concatenate([states, goal], 1).astype(np.float32))


def test_a_goal_error_agent_survives_its_checkpoint(tmp_path):
    from rl.checkpoints import load_agent, save

    agent = DDPG("attention", 8, 12, DDPGConfig(hidden=16, goal_error=True))
    agent.normaliser.update(agent.inputs(np.random.default_rng(0).normal(size=(64, 8))))
    config = {"ddpg": {"hidden": 16, "goal_error": True}, "observe_dofs": False}
    save(tmp_path / "a.pt", agent, config, committed("system1"), {})
    loaded, _ = load_agent(tmp_path / "a.pt")
    x = np.random.default_rng(2).normal(size=(7, 8))
    assert np.array_equal(agent.act(x)[0], loaded.act(x)[0])


def test_goal_error_flags_reach_the_agent_config_and_a_zero_scale_is_refused(capsys):
    from rl.train import main as train_main
    from rl.train import parse_args

    config = parse_args(["--goal-error", "--goal-error-scale", "0.2"])[0]
    assert config.ddpg.goal_error is True and config.ddpg.goal_error_scale == 0.2
    assert parse_args([])[0].ddpg.goal_error is False  # the paper's input stays the default
    with pytest.raises(SystemExit) as exit_info:
        train_main(["--goal-error", "--goal-error-scale", "0"])
    assert exit_info.value.code == 2 and "goal-error-scale" in capsys.readouterr().err


def test_an_update_given_its_built_inputs_matches_one_that_builds_them():
    """train.py builds the goal-error input once, for the normaliser and the update: the same step."""
    rng = np.random.default_rng(4)
    batch = {k: rng.normal(size=(16, 4)).astype(np.float32) for k in ("states", "goals", "next_states")}
    batch.update(
        actions=rng.uniform(-1, 1, (16, 12)).astype(np.float32),
        rewards=-rng.uniform(0, 1, 16).astype(np.float32),
        terminated=rng.random(16) < 0.2,
    )
    agents = []
    for given in (False, True):
        torch.manual_seed(0)
        agent = DDPG("attention", 8, 12, DDPGConfig(hidden=16, goal_error=True))
        inputs = agent.inputs(batch["states"], batch["goals"])
        agent.normaliser.update(inputs)
        agent.update(batch, inputs=inputs if given else None)
        agents.append(agent)
    built, given = (agent.actor.state_dict() for agent in agents)
    assert all(torch.equal(built[k], given[k]) for k in built)
    torch.manual_seed(0)
    untrained = DDPG("attention", 8, 12, DDPGConfig(hidden=16, goal_error=True)).actor.state_dict()
    assert any(not torch.equal(untrained[k], built[k]) for k in built)  # it did step


@pytest.mark.slow
def test_training_with_a_wider_camera_keeps_the_files_beamline_and_camera(tmp_path, capsys):
    """With --camera-scale the episodes trace a wider camera; the checkpoint, the evaluation and the
    beam-lost penalty are the file's own."""
    from rl import checkpoints
    from rl.train import main, train
    from tests.conftest import tiny_train_config

    run_dir = train(tiny_train_config(tmp_path / "run", camera_scale=3.0))
    saved = checkpoints.load(run_dir / "best.pt")
    real = committed("system1")
    assert real.matches(saved["beamline_sha256"])  # evaluate and transfer see the file's beamline
    assert saved["config"]["camera_scale"] == 3.0
    args = ["--beamline", str(SYSTEM1), "--run-dir", str(tmp_path / "r2"), "--total-steps", "32"]
    assert main([*args, "--camera-scale", "0.5"]) == 2
    assert "can only be wider" in capsys.readouterr().err
    assert main([*args, "--camera-scale", "2", "--backend", "surrogate", "--surrogate", __file__]) == 2
    assert "needs --backend raytrace" in capsys.readouterr().err


@pytest.mark.slow
def test_learning_rates_anneal_linearly_from_the_given_step_to_the_fraction_at_the_end(tmp_path, capsys):
    from rl import checkpoints
    from rl.train import TrainConfig, learning_rate_factor, main, parse_args, train

    schedule = TrainConfig(total_steps=1000, lr_anneal_from=600, lr_anneal_to=0.1)
    factors = [learning_rate_factor(schedule, s) for s in (0, 600, 800, 1000, 1200)]
    assert np.allclose(factors, [1.0, 1.0, 0.55, 0.1, 0.1])
    assert learning_rate_factor(TrainConfig(total_steps=1000), 900) == 1.0  # no schedule: constant

    run_dir = train(tiny_train_config(tmp_path / "run", lr_anneal_from=160, lr_anneal_to=0.25))
    saved = checkpoints.load(run_dir / "last.pt")
    assert saved["step"] == 320  # the last updates ran at the end of the schedule
    for name in ("actor_optimiser", "critic_optimiser"):
        assert saved["agent"][name]["param_groups"][0]["lr"] == pytest.approx(0.25 * 3e-4, rel=1e-12)
    plain = checkpoints.load(train(tiny_train_config(tmp_path / "plain")) / "last.pt")
    assert plain["agent"]["actor_optimiser"]["param_groups"][0]["lr"] == 3e-4

    resumed = parse_args(["--resume", str(run_dir), "--total-steps", "640", "--lr-anneal-from", "480"])[0]
    assert (resumed.lr_anneal_from, resumed.lr_anneal_to, resumed.total_steps) == (480, 0.25, 640)
    args = ["--beamline", str(SYSTEM1), "--run-dir", str(tmp_path / "r2"), "--total-steps", "320"]
    assert main([*args, "--lr-anneal-from", "320"]) == 2
    assert "--lr-anneal-from 320: must be before --total-steps 320" in capsys.readouterr().err


def test_a_run_with_paper_goals_trains_and_selects_on_the_papers_box_goals(tmp_path):
    """--paper-goals: every episode's target and every selection pair's is a box goal (independent uniforms
    in the dataset's state box), not a spot: the a-b pairing of real spots is gone."""
    from rl.train import Training

    reference = REPO / "data" / "reference" / "system1_zemax.npz"
    states = np.load(reference)["state"]
    low, high = states.min(0), states.max(0)
    config = tiny_train_config(tmp_path / "run", paper_goals=str(reference), eval_episodes=400, num_envs=400)
    config.backend, config.surrogate = "surrogate", str(REPO / "checkpoints" / "surrogates" / "system1_zemax.pt")
    run = Training(config, tmp_path / "run", None)
    run.envs.reset(seed=0)
    for targets in (run.eval_pairs[2], run.envs._targets):
        assert (targets >= np.maximum(low, [-np.inf, -np.inf, 1e-3, 1e-3]) - 1e-12).all() and (targets <= high).all()
        assert abs(np.corrcoef(targets[:, 2], targets[:, 3])[0, 1]) < 0.15  # a spot's a and b go together
        assert (targets[:, 2] < 0.03).mean() > 0.05  # no spot of the data is that small; a box goal can be
    spots = evaluation_pairs(AlignmentTask(run.task.backend), 400, 0)[2]
    assert (spots[:, 2] < 0.03).mean() == 0.0


def test_checkpoints_trained_on_the_papers_goals_are_scored_on_them(tmp_path, monkeypatch):
    import rl.parallel
    from rl.evaluate import paper_goals, score_checkpoints
    from rl.train import train

    reference = str(REPO / "data" / "reference" / "system1_zemax.npz")
    surrogate = {"backend": "surrogate", "surrogate": str(REPO / "checkpoints" / "surrogates" / "system1_zemax.pt")}
    paths = []
    for name, goals in (("spots", None), ("box", reference)):
        config = tiny_train_config(tmp_path / name, paper_goals=goals, **surrogate)
        paths.append(str(train(config) / "best.pt"))
    with pytest.raises(CheckpointError, match="some were trained on the paper's goals"):
        score_checkpoints(paths, [0], 50, 10)
    cells = []
    monkeypatch.setattr(rl.parallel, "map_cells", lambda function, given, *_: cells.extend(given) or [])
    score_checkpoints(paths[1:], [3], 50, 10)
    score_checkpoints(paths[:1], [3], 50, 10)
    task = AlignmentTask(make_backend("surrogate", SYSTEM1, surrogate["surrogate"]))
    (box_pairs, spot_pairs) = (cell[3] for cell in cells)
    assert np.array_equal(box_pairs[2], paper_goals(task, reference, 50, 3))
    assert np.array_equal(spot_pairs[2], evaluation_pairs(task, 50, 3)[2])
    assert np.array_equal(box_pairs[0], spot_pairs[0])  # the same starts


def test_a_run_with_a_wider_travel_trains_and_is_scored_with_it(tmp_path, monkeypatch):
    """--travel 3: the training envs and the selection task move to 3x the ranges, the checkpoint records
    it, and rl.evaluate's scoring, rl.benchmark's agent cell and its row label move the agent so too."""
    import rl.evaluate
    from rl.benchmark import agent_curves, agent_label
    from rl.evaluate import score_cell
    from rl.train import Training, train

    surrogate = {"backend": "surrogate", "surrogate": str(REPO / "checkpoints" / "surrogates" / "system1_zemax.pt")}
    config = tiny_train_config(tmp_path / "run", travel=3.0, **surrogate)
    run = Training(config, tmp_path / "run", None)
    assert run.task.travel == run.envs.task.travel == 3.0
    best = train(config) / "best.pt"
    saved = torch.load(best, weights_only=False)
    assert saved["config"]["travel"] == 3.0
    assert agent_label(saved, "surrogate system1_zemax.pt").endswith("moves to 3x the ranges]")

    seen = []
    real = rl.evaluate.run_aligner
    monkeypatch.setattr(rl.evaluate, "run_aligner", lambda a, task, *x: seen.append(task.travel) or real(a, task, *x))
    machine = ("surrogate", str(SYSTEM1), surrogate["surrogate"])
    task = AlignmentTask(make_backend(*machine))
    pairs = evaluation_pairs(task, 20, 0)
    score_cell(machine, str(best), 0, pairs, 5, None, False)
    _, wmae_best, _ = agent_curves(str(best), task, pairs, 5, "surrogate system1_zemax.pt")
    assert seen == [3.0, 3.0] and task.travel == 1.0  # the benchmark's own task (the baselines') unchanged
    assert wmae_best.shape == (20, 6)


def test_evaluate_cli_scores_a_paper_goals_checkpoint_on_the_papers_goals(tmp_path, capsys):
    """rl.evaluate CKPT of an agent trained with --paper-goals: the targets are the seed's box goals (the
    per-episode file's final WMAE is that of those pairs), said in the JSON; --target overrides them."""
    import json

    from rl.evaluate import main, paper_goals, run_episodes

    reference = str(REPO / "data" / "reference" / "system1_zemax.npz")
    surrogate = str(REPO / "checkpoints" / "surrogates" / "system1_zemax.pt")
    config = tiny_train_config(tmp_path / "box", paper_goals=reference, backend="surrogate", surrogate=surrogate)
    from rl.train import train

    best = str(train(config) / "best.pt")
    capsys.readouterr()
    out = tmp_path / "episodes.csv"
    assert main([best, "--episodes", "30", "--seed", "4", "--json", "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["targets"] == "the paper's goals"
    task = AlignmentTask(make_backend("surrogate", SYSTEM1, surrogate))
    pairs = evaluation_pairs(task, 30, 4, reference)
    assert np.array_equal(pairs[2], paper_goals(task, reference, 30, 4))
    from rl.aligners.policy import PolicyView
    from rl.checkpoints import load_agent

    agent, saved = load_agent(best)
    with torch.no_grad():
        expected = run_episodes(agent, task, pairs, 10, 0.05, PolicyView.of(saved["config"]))
    rows = [line.split(",") for line in out.read_text().splitlines()[1:]]
    assert np.allclose([float(r[3]) for r in rows], expected.final_wmae, atol=1e-6)
    assert main([best, "--episodes", "5", "--target", "0,0,0.5,0.5", "--json", "--out", str(tmp_path / "t.csv")]) == 0
    assert json.loads(capsys.readouterr().out)["targets"] == "given"
