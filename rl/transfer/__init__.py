"""Sim-to-real, measured so that nothing can leak: agents trained on twins, judged on a machine they never saw.

    python -m rl.transfer prepare --system system1          # split, machine stand-in, calibrated twin
    python -m rl.transfer matrix --system system1 \\
        --agents nominal=checkpoints/agents/system1_paper_recipe_attention.pt \\
        calibrated=runs/transfer-system1-calibrated/best.pt
    python -m rl.transfer matrix --system system1 --quick     # small, for CI
    python -m rl.transfer spread --system system1 --spec beamlines/randomization_narrow.yaml
    python -m rl.transfer machine-twin --system system2     # a traced judge where the MLP is noisier than eps
    python -m rl.transfer matrix --system system2 --machine twin --agents ...

The protocol (docs/sim2real.md). Each ``data/reference/<system>_zemax.npz`` is split once, by a
fixed seed, into a *calibration part* (``--calibration-samples``, 300 by default: what a user would
measure in an hour) and a *machine part* (the rest). The **machine stand-in** is the paper's MLP
fitted to the machine part only (its own held-out error is reported: a judge noisier than epsilon is
no judge); no training and no calibration ever sees the machine part. The **calibrated twin** is the
drawing calibrated on the calibration part only. ``prepare`` writes both
(``checkpoints/surrogates/<system>_machine.pt``, ``beamlines/<system>_calibrated_<N>.yaml``).

``matrix`` evaluates agents (rows: where they trained) in three environments (columns: the nominal
twin, the calibrated twin, the machine stand-in) on the same seeded (initial, target) pairs per
column, and reports per cell: coverage and avg(k) at epsilon 0.05 and 0.1 within max(k) 10 and 50
(the paper's first-hit metric), coverage when the spot must also *stay* within epsilon for three
consecutive readings, and the fraction of episodes that lost the beam (in all ``max(k)`` steps, and before
the first hit at epsilon 0.05, as an operator who stops there would see it, also per step taken). Markdown,
CSV and a plot go to ``results/transfer/<system>/`` (or ``--out``). ``--guard BEAMLINE`` adds, for every
agent, a row of the same agent behind a sensor guard with that beamline as its model
(:class:`rl.aligners.SensorGuard`); with ``--guard-fallback`` the guard, where it would hold the agent still,
takes the model-based aligner's move on the same model instead (rows 'LABEL + guard + model fallback').

``machine-twin`` makes a second, traced machine stand-in, ``beamlines/<system>_machine_twin.yaml``: the
drawing calibrated on the machine part (a seeded tenth of it held out to score it). On system2 the MLP
predicts held-out machine samples to ~0.24 mm, more than epsilon; this twin predicts most of them to
~0.01 mm (its held-out error is printed and written into the file). ``matrix --machine twin`` judges on
it instead of the MLP. It shares the calibrated twin's model form, so it measures what 300 samples
leave unknown of the machine's numbers, not what the drawing's physics lacks; say which judge a figure had.

``spread`` sizes a randomisation spec before training on it: how far its machines move the spot from
the calibrated twin's, beside the twin's residual on the calibration part (never the machine part).

The package by job: :mod:`rl.transfer.protocol` (the split and what is made from each part),
:mod:`rl.transfer.metrics` (columns and cells), :mod:`rl.transfer.report` (tables, plot) and
:mod:`rl.transfer.cli` (the subcommands).
"""

from rl.transfer.cli import build_parser, main
from rl.transfer.metrics import EPSILONS, HOLD, MAX_KS, Column, cell_metrics, columns, evaluate_agent, evaluate_model
from rl.transfer.protocol import REFERENCE, SPLIT_SEED, Paths, judges_report, split_indices, subset

__all__ = [
    "EPSILONS",
    "HOLD",
    "MAX_KS",
    "REFERENCE",
    "SPLIT_SEED",
    "Column",
    "Paths",
    "build_parser",
    "cell_metrics",
    "columns",
    "evaluate_agent",
    "evaluate_model",
    "judges_report",
    "main",
    "split_indices",
    "subset",
]
