"""How well a model predicts measured states: the figures every calibration report prints (mm)."""

from __future__ import annotations

import numpy as np

WMAE_WEIGHTS = np.array([0.5, 0.5, 1.0, 1.0])
"""WMAE = 0.5 |dcx| + 0.5 |dcy| + |da| + |db| (mm): the paper's mean centre error + 2 x mean size error."""
THRESHOLDS = (0.01, 0.05, 0.1)


def wmae(predicted: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """Per-sample WMAE (mm) between state arrays (n, 4)."""
    return (np.abs(np.asarray(predicted, float) - np.asarray(measured, float)) * WMAE_WEIGHTS).sum(-1)


def error_summary(predicted, predicted_valid, measured, measured_valid) -> dict:
    """MAE per component, mean WMAE and the fraction within each threshold, on samples with a spot in
    both; and how often the model and the data agree on whether the beam arrived."""
    predicted, measured = np.asarray(predicted, float), np.asarray(measured, float)
    both = np.asarray(predicted_valid, bool) & np.asarray(measured_valid, bool)
    errors = np.abs(predicted[both] - measured[both])
    w = wmae(predicted[both], measured[both])
    data_lost = ~np.asarray(measured_valid, bool)
    return {
        "samples": int(len(measured)),
        "scored": int(both.sum()),
        "mae": {
            k: float(errors[:, i].mean()) if len(errors) else float("nan") for i, k in enumerate("cx cy a b".split())
        },
        "wmae_mean": float(w.mean()) if len(w) else float("nan"),
        "wmae_median": float(np.median(w)) if len(w) else float("nan"),
        "within": {str(t): float((w <= t).mean()) if len(w) else 0.0 for t in THRESHOLDS},
        "beam_arrival_agreement": float((np.asarray(predicted_valid, bool) == ~data_lost).mean()),
        "lost_in_data": int(data_lost.sum()),
        "lost_in_data_and_model": int((data_lost & ~np.asarray(predicted_valid, bool)).sum()),
        "lost_in_model_only": int((~data_lost & ~np.asarray(predicted_valid, bool)).sum()),
    }


def format_summary(label: str, summary: dict) -> str:
    mae = "  ".join(f"{k} {v:.4f}" for k, v in summary["mae"].items())
    within = "  ".join(f"<= {k}: {100 * v:.1f} %" for k, v in summary["within"].items())
    return (
        f"{label}: mean WMAE {summary['wmae_mean']:.4f} mm (median {summary['wmae_median']:.4f}) on "
        f"{summary['scored']} of {summary['samples']} samples | MAE {mae} | {within} | beam arrival agrees "
        f"on {100 * summary['beam_arrival_agreement']:.1f} % (data lost {summary['lost_in_data']}, also lost in "
        f"model {summary['lost_in_data_and_model']}; lost in model only {summary['lost_in_model_only']})"
    )
