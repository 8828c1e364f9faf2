"""The matrix and the judges as a reader sees them: markdown tables and the coverage plot."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from optics_twin.checkpoint_io import atomic_write
from rl.transfer.metrics import EPSILONS, HOLD, budgets


def judges_markdown(rows: list[dict], system: str) -> str:
    lines = [
        f"| {system} model | scored on | samples | mean WMAE (mm) | median | within 0.05 | within 0.1 "
        "| beam arrival agrees |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['model']} (`{r['file']}`) | {r['rows']} | {r['scored']} | {r['wmae_mean']:.4f} | "
            f"{r['wmae_median']:.4f} | {100 * r['within']['0.05']:.1f} % | {100 * r['within']['0.1']:.1f} % | "
            f"{100 * r['beam_arrival_agreement']:.1f} % |"
        )
    return "\n".join(lines)


def markdown(rows: list[dict], system: str, pairs: int, seeds: list[int]) -> str:
    first, *more = budgets(rows[0])
    lines = [
        f"### {system}: where the agent trained (rows) against where it is evaluated (columns)",
        "",
        f"{pairs} seeded (initial, target) pairs per column and seed, seeds {seeds}; each cell: coverage / avg(k) "
        f"at epsilon 0.05 and 0.1 within max(k) {first} (the paper's first-hit metric)"
        + "".join(f", then within {k}" for k in more)
        + f", then 'held' (within epsilon for {HOLD} consecutive readings, max(k) {first}) and the beam-lost "
        f"fraction in all {max([first, *more])} steps (in brackets: the episodes that lost it before their first "
        f"reading within epsilon 0.05 in max(k) {first}, where an operator would stop, and that per step taken).",
        "",
    ]
    environments = list(dict.fromkeys(r["environment"] for r in rows))
    lines += ["| trained on | " + " | ".join(environments) + " |", "|---|" + "---|" * len(environments)]
    for agent in dict.fromkeys(r["agent"] for r in rows):
        cells = []
        for env in environments:
            r = next(x for x in rows if x["agent"] == agent and x["environment"] == env)
            cells.append(
                f"eps 0.05: **{r[f'coverage_eps0.05_k{first}']:.3f}** / {r[f'avg_k_eps0.05_k{first}']:.2f}, "
                f"eps 0.1: **{r[f'coverage_eps0.1_k{first}']:.3f}** / {r[f'avg_k_eps0.1_k{first}']:.2f}<br>"
                + "".join(
                    f"k {k}: {r[f'coverage_eps0.05_k{k}']:.3f}, {r[f'coverage_eps0.1_k{k}']:.3f}<br>" for k in more
                )
                + f"held: {r[f'held_eps0.05_k{first}']:.3f}, {r[f'held_eps0.1_k{first}']:.3f}; "
                f"lost {100 * r['beam_lost']:.1f} %"
                + (
                    f" (before a hit at eps 0.05: {100 * r[f'lost_before_eps0.05_k{first}']:.1f} %, "
                    f"{100 * r[f'lost_per_step_eps0.05_k{first}']:.2f} % of steps)"
                    if f"lost_before_eps0.05_k{first}" in r
                    else ""
                )
            )
        lines.append(f"| {agent} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(rows: list[dict], path: Path, system: str) -> None:
    from matplotlib.figure import Figure

    environments = list(dict.fromkeys(r["environment"] for r in rows))
    agents = list(dict.fromkeys(r["agent"] for r in rows))
    legend_rows = (len(agents) + 2) // 3
    fig = Figure(figsize=(10, 3.6 + 0.22 * legend_rows))
    axes = fig.subplots(1, len(EPSILONS), sharey=True)
    width = 0.8 / len(agents)
    first = budgets(rows[0])[0]
    for ax, eps in zip(axes, EPSILONS, strict=True):
        for j, agent in enumerate(agents):
            values = [
                next(r for r in rows if r["agent"] == agent and r["environment"] == e)[f"coverage_eps{eps}_k{first}"]
                for e in environments
            ]
            ax.bar(np.arange(len(environments)) + j * width, values, width, label=agent)
        ax.set_xticks(np.arange(len(environments)) + 0.4 - width / 2, environments)
        ax.set_title(f"{system}: coverage, epsilon {eps} mm, max(k) {first}")
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3, axis="y")
    axes[0].set_ylabel("coverage")
    handles, labels = axes[0].get_legend_handles_labels()  # below the panels, where it hides no bar
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=7, title="trained on", title_fontsize=8)
    fig.tight_layout(rect=(0, 0.05 + 0.045 * legend_rows, 1, 1))
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=120))  # whole or not at all
