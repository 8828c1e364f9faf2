"""Sweeps of rl.train recipes and seeds, spread over cores or a cluster with Ray Tune.

    python -m rl.sweep sweeps/system2_her.yaml                 # a local Ray on this machine's cores
    python -m rl.sweep sweeps/system2_her.yaml --cpus 2        # at most 2 trials at once
    python -m rl.sweep sweeps/system2_her.yaml --address auto  # join a cluster (`ray start --head` on its head)

A sweep file names a base recipe (``rl.train`` options by their TrainConfig names, ``ddpg:`` for the
agent's), the options to vary (``grid``: every combination; or ``random: {samples, seed}``: that many
seeded draws from the lists) and the seeds. Each recipe x seed is one trial, an ordinary ``rl.train``
run folder under ``<out>/trials/``. Trials run as Ray Tune trials, one CPU each (one torch thread); without
Ray installed (``pip install -e ".[scale]"``) or with ``--serial`` they run one after the other, said once.

An interrupted sweep resumes where it stopped: the same command skips finished trials (``done.json``),
resumes those with a checkpoint (``rl.train --resume``) and starts the rest. At the end each trial's best
checkpoint is scored on held-out pairs (``evaluate.pair_seed``, never the runs' selection pairs) at eps 0.1
and 0.05 within ``evaluate.max_steps``; ``<out>/table.md`` (and ``table.csv``) has one row per recipe, the
mean +- sample std over seeds, and ``<out>/curves.png`` every trial's selection coverage against steps.

Example sweep file::

    name: system2_her            # out: runs/sweeps/<name> unless --out
    base: {beamline: beamlines/system2.yaml, total_steps: 250000, camera_scale: 3}
    grid: {her_ratio: [0.5, 0.8]}
    seeds: [0, 1, 2]
    evaluate: {pairs: 500, pair_seed: 0, max_steps: 10}

Exit status 0 when every trial finished, 1 when some failed, 2 on bad input.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from optics_twin import cli
from optics_twin.checkpoint_io import atomic_write_rows, atomic_write_text
from optics_twin.errors import OpticsTwinError, UsageError, error_exit
from optics_twin.schema import read_yaml
from rl.evaluate import HELD_OUT_EPSILONS, sample_sd
from rl.learning_curves import plot_sweep_curves

MAX_TRIALS = 1000


class Random(BaseModel):
    model_config = ConfigDict(extra="forbid")
    samples: int = Field(ge=1, le=MAX_TRIALS)
    seed: int = Field(default=0, ge=0)


class Evaluation(BaseModel):
    model_config = ConfigDict(extra="forbid")
    pairs: int = Field(default=500, ge=1, le=100_000)
    pair_seed: int = Field(default=0, ge=0)
    max_steps: int = Field(default=10, ge=1, le=1000)


class SweepSpec(BaseModel):
    """A sweep file (see the module docstring)."""

    model_config = ConfigDict(extra="forbid")
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]{1,80}$")
    base: dict[str, Any] = Field(default_factory=dict)
    grid: dict[str, list[Any]] = Field(default_factory=dict)
    random: Random | None = None
    seeds: list[int] = Field(min_length=1, max_length=MAX_TRIALS)
    evaluate: Evaluation = Field(default_factory=Evaluation)


@dataclasses.dataclass(frozen=True)
class Trial:
    """One recipe (a choice of the varied options) at one seed, and its run folder."""

    recipe: str
    seed: int
    options: dict
    run_dir: Path

    @property
    def name(self) -> str:
        return f"{self.recipe}-seed{self.seed}"


def read_spec(path: str) -> SweepSpec:
    """The sweep file, bounded and checked (one line naming the field on an error)."""
    raw, _ = read_yaml(path, "sweep file")
    try:
        return SweepSpec.model_validate(raw)
    except ValidationError as error:
        first = error.errors()[0]
        where = ".".join(map(str, first["loc"])) or "(top level)"
        raise UsageError(f"{path}: field {where}: {first['msg']}") from None


def recipes(spec: SweepSpec) -> list[dict]:
    """The option choices: every combination of ``grid`` or, with ``random``, its seeded draws."""
    names = list(spec.grid)
    if not names:
        return [{}]
    combos = [dict(zip(names, values, strict=True)) for values in itertools.product(*spec.grid.values())]
    if spec.random is None:
        return combos
    rng = np.random.default_rng(spec.random.seed)
    picks = rng.choice(len(combos), size=min(spec.random.samples, len(combos)), replace=False)
    return [combos[i] for i in sorted(picks)]


def recipe_name(choice: dict) -> str:
    return "-".join(f"{k}={v}" for k, v in choice.items()) or "base"


def trial_config(spec: SweepSpec, choice: dict, seed: int, run_dir: Path):
    """The trial's TrainConfig, every field checked as rl.train checks its options. Its files (beamline,
    surrogate, randomisation) stay as the sweep file names them, relative to the sweep's working directory,
    where every trial runs (:func:`run_with_ray`): so its checkpoints name them as an ``rl.train`` run's do,
    and load from any checkout of the repository."""
    from rl.train import config_from_dict

    options = {**spec.base, **choice, "seed": seed}
    ddpg = dict(options.pop("ddpg", None) or {})
    ddpg.update({k.removeprefix("ddpg."): options.pop(k) for k in list(options) if k.startswith("ddpg.")})
    where = f"sweep {spec.name}, trial {recipe_name(choice)}"
    config = config_from_dict({**options, "ddpg": ddpg}, where, recorded=False)  # rl.train's defaults
    return dataclasses.replace(config, run_dir=str(run_dir.resolve()))


def plan(spec: SweepSpec, out: Path) -> list[Trial]:
    trials = []
    for choice in recipes(spec):
        for seed in spec.seeds:
            recipe = recipe_name(choice)
            trials.append(Trial(recipe, seed, choice, out / "trials" / f"{recipe}-seed{seed}"))
    if len(trials) > MAX_TRIALS:
        raise UsageError(f"sweep {spec.name}: {len(trials)} trials, more than {MAX_TRIALS}")
    if len({t.run_dir for t in trials}) != len(trials):
        raise UsageError(f"sweep {spec.name}: two trials share a run folder (repeated seeds or grid values?)")
    for trial in trials:  # every trial's options checked before any trial runs
        trial_config(spec, trial.options, trial.seed, trial.run_dir)
    return trials


def run_trial(spec: SweepSpec, trial: Trial) -> dict:
    """Train (or resume) one trial, score its best checkpoint on the held-out pairs, write ``done.json``."""
    import torch

    from rl.evaluate import score_checkpoints
    from rl.train import train

    torch.set_num_threads(1)
    started = time.perf_counter()
    config = trial_config(spec, trial.options, trial.seed, trial.run_dir)
    resume = (trial.run_dir / "last.pt").is_file() and (trial.run_dir / "buffer.npz").is_file()
    if trial.run_dir.exists() and not resume:  # a trial stopped before its first checkpoint: start it again
        train(config, overwrite=True)
    else:
        train(config, resume=resume)
    e = spec.evaluate
    rows, _ = score_checkpoints([str(trial.run_dir / "best.pt")], [e.pair_seed], e.pairs, e.max_steps)
    figures = {k: float(v) for k, v in rows[0].items() if k.startswith(("coverage_", "avg_k_", "beam_lost_"))}
    done = {
        "trial": trial.name,
        "recipe": trial.recipe,
        "seed": trial.seed,
        **figures,
        "seconds": round(time.perf_counter() - started, 1),
    }
    atomic_write_text(trial.run_dir / "done.json", json.dumps(done, indent=1))
    return done


def finished(trial: Trial) -> dict | None:
    path = trial.run_dir / "done.json"
    return json.loads(path.read_text()) if path.is_file() else None


def run_with_ray(spec: SweepSpec, trials: list[Trial], out: Path, cpus: int | None, address: str | None) -> None:
    import ray
    from ray import tune

    os.environ.setdefault("RAY_CHDIR_TO_TRIAL_DIR", "0")  # trials keep the sweep's working directory
    here = os.getcwd()  # ... and say so, for a worker that started elsewhere (a cluster's, on a shared disk)
    if address:
        ray.init(address=address, log_to_driver=False)
    else:
        ray.init(num_cpus=cpus or os.cpu_count(), include_dashboard=False, log_to_driver=False)
    by_name = {t.name: t for t in trials}

    def trainable(params):
        os.environ["OMP_NUM_THREADS"] = "1"
        os.chdir(here)
        tune.report(run_trial(spec, by_name[params["trial"]]))

    tuner = tune.Tuner(
        tune.with_resources(trainable, {"cpu": 1}),
        param_space={"trial": tune.grid_search([t.name for t in trials])},
        tune_config=tune.TuneConfig(max_concurrent_trials=cpus or None),
        run_config=tune.RunConfig(name="tune", storage_path=str((out / "ray").resolve()), verbose=1),
    )
    try:
        tuner.fit()
    finally:
        ray.shutdown()


def summarise(spec: SweepSpec, trials: list[Trial], out: Path) -> list[dict]:
    """One row per recipe: mean and sample std over its finished seeds of every held-out figure."""
    rows = []
    for recipe in dict.fromkeys(t.recipe for t in trials):
        done = [d for t in trials if t.recipe == recipe and (d := finished(t))]
        row: dict[str, Any] = {"recipe": recipe, "seeds": len(done)}
        for key in [f"{m}_{e}" for e in HELD_OUT_EPSILONS for m in ("coverage", "avg_k", "beam_lost")]:
            values = np.array([d[key] for d in done], float)
            row[key] = float(values.mean()) if len(values) else float("nan")
            row[f"{key}_std"] = sample_sd(values)
        rows.append(row)
    e = spec.evaluate
    header = " | ".join(f"eps {eps}: coverage / avg(k) / beam lost" for eps in HELD_OUT_EPSILONS)
    lines = [
        f"### sweep {spec.name}: held-out figures per recipe",
        "",
        f"{e.pairs} pairs of pair seed {e.pair_seed}, within {e.max_steps} steps; "
        + ("mean ± sample std over seeds." if max(r["seeds"] for r in rows) > 1 else "one seed, no spread."),
        "",
        f"| recipe | seeds | {header} |",
        "|---|---|" + "---|" * len(HELD_OUT_EPSILONS),
    ]

    def cell(row, key, digits):
        spread = f" ± {row[key + '_std']:.{digits}f}" if row["seeds"] > 1 else ""
        return f"{row[key]:.{digits}f}{spread}"

    for row in rows:
        cells = [
            f"{cell(row, f'coverage_{eps}', 3)} / {cell(row, f'avg_k_{eps}', 2)} / {cell(row, f'beam_lost_{eps}', 3)}"
            if row["seeds"]
            else "no trial finished yet"
            for eps in HELD_OUT_EPSILONS
        ]
        lines.append(f"| {row['recipe']} | {row['seeds']} | " + " | ".join(cells) + " |")
    atomic_write_text(out / "table.md", "\n".join(lines) + "\n")
    atomic_write_rows(out / "table.csv", rows)
    by_recipe: dict[str, list[Path]] = {}
    for trial in trials:
        by_recipe.setdefault(trial.recipe, []).append(trial.run_dir)
    plot_sweep_curves(by_recipe, out / "curves.png", spec.name)
    return rows


def build_parser() -> cli.Parser:
    parser = cli.Parser(prog="python -m rl.sweep", description=__doc__.split("\n\n")[0])
    parser.add_argument("spec", type=cli.existing_file, help="sweep file (YAML)")
    parser.add_argument("--out", type=cli.output_folder, help="sweep folder (default runs/sweeps/<name>)")
    parser.add_argument("--cpus", type=cli.positive_int, help="trials at once (default: every core; local Ray)")
    parser.add_argument("--address", help="a running Ray cluster to join ('auto', or HOST:PORT)")
    parser.add_argument("--serial", action="store_true", help="run the trials one after the other, without Ray")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        spec = read_spec(args.spec)
        out = Path(args.out or f"runs/sweeps/{spec.name}")
        trials = plan(spec, out)
        out.mkdir(parents=True, exist_ok=True)
        pending = [t for t in trials if finished(t) is None]
        print(f"sweep {spec.name}: {len(trials)} trials, {len(trials) - len(pending)} finished, {len(pending)} to run")
        started = time.perf_counter()
        if pending:
            from optics_twin.extras import installed

            ray_missing = not installed("ray")
            if args.serial or ray_missing:
                if ray_missing:
                    print("Ray is not installed (pip install -e '.[scale]'): running the trials one after the other")
                for trial in pending:
                    print(f"trial {trial.name} ...", flush=True)
                    run_trial(spec, trial)
            else:
                run_with_ray(spec, pending, out, args.cpus, args.address)
        rows = summarise(spec, trials, out)
    except OpticsTwinError as error:
        return error_exit(error)
    print((out / "table.md").read_text())
    print(f"{time.perf_counter() - started:.0f} s; wrote {out}/table.md, table.csv, curves.png")
    return 0 if all(r["seeds"] == len(spec.seeds) for r in rows) else 1


if __name__ == "__main__":  # run as rl.sweep, not __main__: Ray workers import the cells' functions by name
    from rl.sweep import main as module_main

    sys.exit(module_main())
