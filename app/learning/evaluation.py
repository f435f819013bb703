"""Measured performance of a policy run: H̄, C̄ and R̄ = H̄ − α·C̄ (paper, Table 1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EvaluationSummary:
    """Averages over `revolutions` revolutions: h_bar (px), c_bar (notches), r_bar = h̄ − α·c̄."""

    h_bar: float
    c_bar: float
    r_bar: float
    revolutions: int


def summarize(h_bars: np.ndarray, costs: np.ndarray, alpha: float) -> EvaluationSummary:
    """Summarise a run from per-revolution H̄ (n,) in px and control costs C (n,) in notches."""
    h_bars = np.asarray(h_bars, dtype=float)
    costs = np.asarray(costs, dtype=float)
    if h_bars.ndim != 1 or h_bars.size == 0:
        raise ValueError(f"h_bars must be a non-empty 1-D array, got shape {h_bars.shape}")
    if costs.shape != h_bars.shape:
        raise ValueError(f"costs shape {costs.shape} != h_bars shape {h_bars.shape}")
    if not (np.all(np.isfinite(h_bars)) and np.all(np.isfinite(costs))):
        raise ValueError("h_bars and costs must be finite")
    if not np.isfinite(alpha) or alpha < 0:
        raise ValueError(f"alpha must be finite and >= 0, got {alpha}")
    h_bar, c_bar = float(h_bars.mean()), float(costs.mean())
    return EvaluationSummary(h_bar, c_bar, h_bar - alpha * c_bar, int(h_bars.size))
