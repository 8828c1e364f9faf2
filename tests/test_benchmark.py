"""Baselines and the results table: each optimiser improves WMAE on an easy target, measurements are
counted as documented, the table has the paper's layout, and --quick runs end to end."""

import numpy as np
import pytest

from optics_twin.backends import make_backend
from rl.baselines import METHODS, BaselineSettings, coverage_and_avg_k, run_method
from rl.benchmark import ALIGNERS, markdown_table, read_paper_figures, summarise
from rl.benchmark import main as benchmark_main
from rl.env import AlignmentTask
from tests.conftest import REPO, SYSTEM1

SMALL = BaselineSettings(de_population=12, ga_population=12, pso_population=12, bo_random_points=300, cma_population=12)


@pytest.fixture(scope="module")
def easy_pairs():
    task = AlignmentTask(make_backend("raytrace", SYSTEM1))
    rng = np.random.default_rng(4)
    dofs0 = rng.uniform(task.low, task.high, (4, 12)) * 0.3
    target_dofs = np.clip(dofs0 + rng.normal(scale=0.05, size=dofs0.shape), task.low, task.high)
    targets, valid = task.backend.state(target_dofs)
    assert valid.all() and task.backend.state(dofs0)[1].all()
    return task, dofs0, targets


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.slow
def test_each_baseline_improves_wmae_on_an_easy_target(method, easy_pairs):
    task, dofs0, targets = easy_pairs
    pairs, iterations = (2, 8) if method == "TuRBO" else (4, 25)  # TuRBO fits a GP per query: keep CI short
    trace = run_method(method, task, dofs0[:pairs], targets[:pairs], iterations=iterations, seed=0, settings=SMALL)
    assert trace.best_wmae.shape == (pairs, iterations + 1)
    assert np.all(np.diff(trace.best_wmae, axis=1) <= 0)  # best-so-far never gets worse
    # BO (UCB) explores the whole 12-D box and improves more slowly than the population methods
    factor = 0.9 if method in ("BO", "TuRBO") else 0.7
    assert trace.best_wmae[:, -1].mean() < factor * trace.best_wmae[:, 0].mean()
    per_iteration = np.diff(trace.measurements)
    assert trace.measurements[0] == 1
    if method == "NM":  # the first iteration measures the simplex (D + 1); then 1 to D + 2 each
        assert 13 <= per_iteration[0] <= 27 and np.all((per_iteration[1:] >= 0) & (per_iteration[1:] <= 14))
    else:
        population = {"DE": 12, "GA": 12, "PSO": 12, "BO": 1, "CMA-ES": 12, "TuRBO": 1}[method]
        assert np.all(per_iteration[1:] == population)


def test_baselines_are_reproducible(easy_pairs):
    task, dofs0, targets = easy_pairs
    a = run_method("DE", task, dofs0, targets, 4, seed=3, settings=SMALL).best_wmae
    b = run_method("DE", task, dofs0, targets, 4, seed=3, settings=SMALL).best_wmae
    assert np.array_equal(a, b)


def test_coverage_and_avg_k_follow_the_papers_definitions():
    best = np.array([[1.0, 0.2, 0.04, 0.04], [1.0, 0.9, 0.8, 0.08], [0.5, 0.5, 0.5, 0.5]])
    coverage, avg_k, first = coverage_and_avg_k(best, epsilon=0.05, max_k=3)
    assert coverage == pytest.approx(1 / 3) and first.tolist() == [2, 3, 3] and avg_k == pytest.approx(8 / 3)
    coverage, _, first = coverage_and_avg_k(best, epsilon=0.1, max_k=3)
    assert coverage == pytest.approx(2 / 3) and first.tolist() == [2, 3, 3]


def test_table_has_the_papers_layout_and_prints_paper_figures(tmp_path):
    curve = np.tile(np.linspace(1.0, 0.0, 51), (5, 1))
    curves = {"Ours (action attention)": [(curve, 1 + np.arange(51))] * 2, "DE": [(curve * 2, 1 + 50 * np.arange(51))]}
    rows = summarise(curves)
    assert len(rows) == 2 * 2 * 3 and {r["max_k"] for r in rows} == {10, 20, 50}
    paper_csv = tmp_path / "paper.csv"
    paper_csv.write_text(
        "# note\nsystem,method,epsilon,max_k,coverage,avg_k\nsystem1,DE,0.05,10,0.42,7.5\nsystem1,GA,0.1,10,,\n"
    )
    paper = read_paper_figures(paper_csv, "system1")
    assert paper == {("DE", 0.05, 10): (0.42, 7.5)}
    table = markdown_table(rows, paper, "system1, raytrace")
    header = [line for line in table.splitlines() if line.startswith("| method")][0]
    assert header.count("|") == 8 and "eps 0.05, max(k) 10" in header and "eps 0.1, max(k) 50" in header
    de_row = [line for line in table.splitlines() if line.startswith("| DE |")][0]
    assert "*paper 0.420 / 7.50*" in de_row
    assert "mean beam measurements" in table


def test_a_paper_system_with_no_figures_is_refused_before_any_cell_runs(tmp_path, capsys):
    out = tmp_path / "typo"
    argv = ["--beamline", str(SYSTEM1), "--quick", "--paper-system", "sytem1", "--out", str(out)]
    assert benchmark_main(argv) == 2
    error = capsys.readouterr().err
    assert "--paper-system sytem1" in error and "paper_table1.csv" in error
    assert not (out / "table.md").exists()


@pytest.mark.slow
def test_quick_benchmark_runs_end_to_end(tmp_path):
    out = tmp_path / "quick"
    assert benchmark_main(["--beamline", str(SYSTEM1), "--quick", "--out", str(out)]) == 0
    for name in ("table.csv", "table.md", "coverage.png", "command.txt"):
        assert (out / name).exists(), name
    rows = (out / "table.csv").read_text().splitlines()
    assert len(rows) == 1 + (len(METHODS) + len(ALIGNERS)) * 2  # two epsilons at max(k) 10 (--quick)


def test_agent_rows_say_when_the_agent_learnt_on_another_environment():
    from rl.benchmark import agent_curves
    from rl.evaluate import evaluation_pairs

    checkpoint = REPO / "checkpoints" / "agents" / "system1_paper_recipe_attention.pt"  # trained on the tracer
    surrogate = REPO / "checkpoints" / "surrogates" / "system1_twin.pt"
    task = AlignmentTask(make_backend("surrogate", SYSTEM1, surrogate=surrogate))
    pairs = evaluation_pairs(task, 3, seed=0)
    label, best, measurements = agent_curves(str(checkpoint), task, pairs, 5, "system1_twin")
    assert label == "Ours (action attention) [trained on raytrace]"
    assert best.shape == (3, 6) and np.all(np.diff(best, axis=1) <= 0)
    assert list(measurements) == [1, 2, 3, 4, 5, 6]
    label, *_ = agent_curves(str(checkpoint), task, pairs, 5, "raytrace")
    assert label == "Ours (action attention)"
    from rl.benchmark import agent_label

    saved = {"agent_kind": "attention", "config": {"backend": "raytrace", "paper_goals": "x.npz"}}
    assert agent_label(saved, "raytrace") == "Ours (action attention) [trained on raytrace, the paper's goals]"


def test_turbo_goes_on_when_xopt_finds_no_candidate(easy_pairs, monkeypatch):
    """Xopt/BoTorch can raise "Lower bounds cannot exceed upper bounds" when the trust region, the travel
    box and the ranges do not intersect: the run must go on with a query within the travel limit."""
    import torch

    default_dtype = torch.get_default_dtype()
    try:  # importing Xopt's generators sets torch's default dtype to float64 for the whole process
        from xopt.generators.bayesian import ExpectedImprovementGenerator
    finally:
        torch.set_default_dtype(default_dtype)

    calls = {"n": 0}
    original = ExpectedImprovementGenerator.generate

    def flaky(self, n):
        calls["n"] += 1
        if calls["n"] % 2 == 0:
            raise ValueError("Lower bounds cannot exceed upper bounds.")
        return original(self, n)

    monkeypatch.setattr(ExpectedImprovementGenerator, "generate", flaky)
    task, dofs0, targets = easy_pairs
    trace = run_method("TuRBO", task, dofs0[:1], targets[:1], 4, seed=0, settings=SMALL)
    assert calls["n"] == 4 and np.isfinite(trace.best_wmae).all()
    assert (np.diff(trace.best_wmae[0]) <= 0).all()


@pytest.mark.slow
def test_a_perturbed_machine_is_benchmarked_against_its_calibrated_file(tmp_path, capsys):
    out = tmp_path / "perturbed"
    spec = REPO / "beamlines" / "randomization.yaml"
    argv = ["--beamline", str(SYSTEM1), "--quick", "--methods", "model"]
    assert benchmark_main([*argv, "--perturb", str(spec), "--out", str(out)]) == 0
    assert "perturbed by randomization.yaml (machine seed 0)" in (out / "table.md").read_text()
    surrogate = ["--backend", "surrogate", "--surrogate", str(REPO / "checkpoints" / "surrogates" / "system1_twin.pt")]
    assert benchmark_main([*argv, *surrogate, "--perturb", str(spec), "--out", str(tmp_path / "s")]) == 2
    assert "--perturb: the perturbed machine is a traced one" in capsys.readouterr().err
    assert benchmark_main([*argv, "--perturb", str(tmp_path / "absent.yaml"), "--out", str(tmp_path / "x")]) == 2
    assert "absent.yaml: cannot read the randomisation spec" in capsys.readouterr().err


def test_a_one_seed_table_prints_no_spread_and_a_three_seed_one_does():
    import numpy as np

    from rl.benchmark import markdown_table, summarise

    rng = np.random.default_rng(0)

    def run():
        return np.minimum.accumulate(rng.uniform(0, 0.3, (20, 51)), axis=1), 1 + np.arange(51)

    one = markdown_table(summarise({"OURS": [run()]}), {}, "one")
    three = markdown_table(summarise({"OURS": [run(), run(), run()]}), {}, "three")
    assert "±" not in one and "one seed, no spread" in one
    assert three.count("±") >= 4 and "mean ± sample std over seeds" in three


@pytest.mark.slow
def test_cells_on_a_local_ray_give_the_serial_table_cell_by_cell(tmp_path):
    """Every figure of a benchmark table (not its timings) is the same whether its cells ran one after the other
    or as Ray tasks on two workers; a perturbed machine with readout noise included."""
    import csv

    pytest.importorskip("ray")
    from rl.benchmark import main

    spec = str(REPO / "beamlines" / "randomization.yaml")
    args = ["--beamline", str(SYSTEM1), "--perturb", spec, "--methods", "NM", "LM-Broyden", "model"]
    args += ["--pairs", "6", "--seeds", "0", "1", "--max-k", "10"]
    assert main([*args, "--out", str(tmp_path / "serial")]) == 0
    assert main([*args, "--workers", "2", "--out", str(tmp_path / "ray")]) == 0

    def figures(folder):
        with open(folder / "table.csv", newline="") as handle:
            return [{k: v for k, v in row.items() if k != "seconds_per_episode"} for row in csv.DictReader(handle)]

    assert figures(tmp_path / "ray") == figures(tmp_path / "serial")


def test_training_seeds_pool_into_one_row_with_the_spread_over_checkpoints(tmp_path):
    """Two checkpoints of one agent kind: without pooling two rows (file names added), each seed a run; with
    --pool-training-seeds one row whose runs are the checkpoints, each on both seeds' pairs together."""
    import csv
    import shutil

    agent = REPO / "checkpoints" / "agents" / "system1_agent.pt"
    copies = [str(shutil.copy(agent, tmp_path / f"seed{i}.pt")) for i in (1, 2)]
    base = ["--beamline", str(SYSTEM1), "--methods", "GA", "--quick", "--pairs", "5", "--seeds", "0", "1"]

    def table(*extra):
        out = tmp_path / ("pooled" if extra else "apart")
        assert benchmark_main([*base, "--agents", *copies, "--out", str(out), *extra]) == 0
        rows = list(csv.DictReader(open(out / "table.csv")))
        return {(r["method"], r["epsilon"], r["max_k"]): r for r in rows}, (out / "table.md").read_text()

    apart, _ = table()
    pooled, text = table("--pool-training-seeds")
    rows_apart = sorted({m for m, *_ in apart if m.startswith("Ours")})
    assert rows_apart == ["Ours (action attention) (seed1)", "Ours (action attention) (seed2)"]
    row = pooled[("Ours (action attention) (2 training seeds)", "0.05", "10")]
    assert row["seeds"] == "2" and row["pairs"] == "10"  # two checkpoints, each on 2 x 5 pairs
    one = apart[("Ours (action attention) (seed1)", "0.05", "10")]  # its two seeds' coverages, 5 pairs each
    assert float(row["coverage"]) == pytest.approx(float(one["coverage"]))  # the same checkpoint twice
    assert float(row["coverage_std"]) == 0.0  # ... so no spread over training seeds
    assert pooled[("GA", "0.05", "10")]["seeds"] == "2"  # baselines stay per pair seed
    assert "over their training seeds" in text


def test_paper_goals_are_independent_uniforms_in_the_reference_state_box(tmp_path, capsys):
    from scipy import stats

    from rl.evaluate import paper_goals

    reference = REPO / "data" / "reference" / "system1_zemax.npz"
    states = np.load(reference)["state"]
    low, high = states.min(0), states.max(0)
    task = AlignmentTask(make_backend("raytrace", SYSTEM1))
    goals = paper_goals(task, reference, 4000, seed=0)
    assert np.array_equal(goals, paper_goals(task, reference, 4000, seed=0))
    assert not np.array_equal(goals, paper_goals(task, reference, 4000, seed=1))
    assert (goals >= np.maximum(low, [-np.inf, -np.inf, 1e-3, 1e-3]) - 1e-12).all() and (goals <= high).all()
    for j in range(4):  # each component uniform over the whole box, the lost rows' zeros included for a, b
        assert stats.kstest((goals[:, j] - low[j]) / (high[j] - low[j]), "uniform").pvalue > 1e-3
    assert np.abs(np.corrcoef(goals.T)[np.triu_indices(4, 1)]).max() < 0.05  # no spot's a-b relation
    # rl.benchmark draws its targets so, says so in the title, and refuses a box the sensor cannot hold
    out = tmp_path / "paper_goals"
    argv = ["--beamline", str(SYSTEM1), "--quick", "--methods", "DE", "--paper-goals", str(reference)]
    assert benchmark_main([*argv, "--out", str(out)]) == 0
    assert "the paper's goals (the state box of system1_zemax.npz)" in (out / "table.md").read_text()
    wrong = REPO / "data" / "reference" / "system2_zemax.npz"  # its spots reach past system1's sensor
    assert benchmark_main([*argv[:-1], str(wrong), "--out", str(tmp_path / "x")]) == 2
    assert "system2_zemax.npz: its states reach past" in capsys.readouterr().err


def test_paper_goals_bound_reaches_the_spots_the_mlp_makes_and_counts_where_the_beam_arrives():
    """benchmarks.paper_goals: the surrogate's heads are what it predicts where the beam arrives; a goal that
    is the spot of an in-range configuration is found again (the bound is not loose), and a goal only reachable
    where the network says the beam is lost is not counted in the second figure."""
    import torch

    from benchmarks.paper_goals import least_wmae, network
    from optics_twin.surrogate import load as load_surrogate

    surrogate = load_surrogate(REPO / "checkpoints" / "surrogates" / "system1_zemax.pt")
    rng = np.random.default_rng(0)
    dofs = torch.tensor(rng.uniform(surrogate.dof_low, surrogate.dof_high, (20, 12)), dtype=torch.float32)
    with torch.no_grad():
        heads, logit = surrogate.heads_torch(dofs)
        states, valid = surrogate.predict_torch(dofs)
    assert torch.equal(valid, logit > 0) and torch.equal(states[valid], heads[valid])

    state_of, n_dofs = network(surrogate)
    goals = states[valid].numpy()[:8]
    best, arrived = least_wmae(state_of, n_dofs, goals, 1.0, 4, seed=0)
    assert np.median(best) < 0.01 and (arrived >= best).all()
    never = lambda u: (state_of(u)[0], torch.zeros(len(u), dtype=torch.bool))  # noqa: E731
    assert np.isinf(least_wmae(never, n_dofs, goals, 1.0, 2, seed=0)[1]).all()
    # the network fitted the paper's way never says lost: both of its figures are the same
    paper_state_of, _ = network(load_surrogate(REPO / "checkpoints" / "surrogates" / "system1_zemax_paper.pt"))
    best, arrived = least_wmae(paper_state_of, n_dofs, goals, 1.0, 4, seed=0)
    assert np.array_equal(best, arrived) and np.median(best) < 0.1  # the two fits differ by ~0.02-0.05 mm


def test_the_paper_moves_file_is_system1_with_a_unit_of_action_of_1_mm_and_1_degree():
    """beamlines/system1_paper_moves.yaml moves as the paper's code does (an action's raw numbers added to the
    DOFs); everything a trace reads is system1.yaml's."""
    import optics_twin

    paper, ours = optics_twin.load(REPO / "beamlines" / "system1_paper_moves.yaml"), optics_twin.load(SYSTEM1)
    assert paper.dof_names == ours.dof_names
    assert np.array_equal(paper.dof_bounds[0], ours.dof_bounds[0]) and np.array_equal(
        paper.dof_bounds[1], ours.dof_bounds[1]
    )
    tilts = np.array([name.split(".")[1].startswith("tilt") for name in ours.dof_names])
    assert np.array_equal(paper.dof_steps, np.ones(12))
    assert np.array_equal(ours.dof_steps, np.where(tilts, 0.5, 1.0))  # half of each range
    dofs = np.random.default_rng(3).uniform(*ours.dof_bounds, (16, 12))
    a, b = paper.state(dofs, seed=0), ours.state(dofs, seed=0)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
