"""A study's outputs: the cells as Parquet and CSV, summary.md with bootstrap CIs over seeds, and
the figures (R̄ against α, exploration, N_s; k-means against uniform)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.csv
import pyarrow.parquet
from matplotlib.figure import Figure
from scipy.stats import bootstrap

from app.experiments.study_grid import ON_LINE

CONFIG_COLUMNS = ("learner", "features", "grounding", "n_states", "exploration", "budget", "alpha")
# Learners whose state is not grounded: their grounding and N_s mean nothing (the summary's "—").
UNGROUNDED = ("tile_q", "ppo")
SUMMARY_COLUMNS = (
    ("r_bar", "R̄"),
    ("h_bar", "H̄"),
    ("c_bar", "C̄"),
    ("r_hat_error", "|R̂ − R̄|/R̄"),
    ("regret", "regret"),
)
BOOTSTRAP_RESAMPLES = 2000
# A learner "within 3 %": its R̄ at most 3 % below the best fixed threshold's, at its α and seed.
TOLERANCE = 0.03


def write_cells(
    rows: Sequence[dict[str, Any]], oracle: Sequence[dict[str, Any]], out: Path
) -> None:
    """cells.parquet and cells.csv, one row per configuration × α × seed, and oracle.csv, one
    per fixed threshold and seed: every number of the summary can be recomputed from them."""
    table = pa.Table.from_pylist(list(rows))
    pyarrow.parquet.write_table(table, out / "cells.parquet")
    pyarrow.csv.write_csv(table, out / "cells.csv")
    pyarrow.csv.write_csv(pa.Table.from_pylist(list(oracle)), out / "oracle.csv")


def groups(rows: Sequence[dict[str, Any]]) -> dict[tuple, list[dict[str, Any]]]:
    """The cells of each configuration and α (over seeds), in a stable order."""
    grouped: dict[tuple, list[dict[str, Any]]] = {}
    for row in sorted(rows, key=lambda r: tuple(r[c] for c in CONFIG_COLUMNS)):
        grouped.setdefault(tuple(row[c] for c in CONFIG_COLUMNS), []).append(row)
    return grouped


def relative_regrets(cells: Sequence[dict[str, Any]]) -> np.ndarray:
    """(R̄ of the best fixed threshold − R̄) / R̄ of that threshold, per cell (seed)."""
    return np.array([c["regret"] / abs(c["best_r_bar"]) for c in cells], dtype=float)


def mean_ci(values: Sequence[float], seed: int = 0) -> tuple[float, float, float]:
    """The mean and its 95 % bootstrap CI (BCa, SciPy); the CI is NaN with fewer than 3 values,
    and all three are NaN where a value is (R̂ of a model-free learner, which has no model)."""
    data = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(data)):
        return math.nan, math.nan, math.nan
    mean = float(data.mean())
    if data.size < 3 or np.ptp(data) == 0:
        return mean, (mean if data.size >= 3 else math.nan), (mean if data.size >= 3 else math.nan)
    result = bootstrap(
        (data,), np.mean, n_resamples=BOOTSTRAP_RESAMPLES, random_state=seed, method="BCa"
    )
    return mean, float(result.confidence_interval.low), float(result.confidence_interval.high)


def summary_markdown(rows: Sequence[dict[str, Any]], command: str) -> str:
    """Per configuration and α: the mean and 95 % bootstrap CI over seeds of each measure."""
    lines = [
        "# Study summary",
        "",
        f"Produced by `{command}`. Means over seeds with 95 % bootstrap CIs (BCa, "
        f"{BOOTSTRAP_RESAMPLES} resamples). Regret = R̄ of the best fixed threshold at the same α "
        "and seed − the learner's R̄: negative where the learner beats every threshold.",
        "",
        "| learner | features | grounding | N_s | exploration | budget | α | seeds | "
        + " | ".join(label for _, label in SUMMARY_COLUMNS)
        + f" | R̄ median | seeds within {TOLERANCE:.0%} | threshold policies |",
        "|---|---|---|---|---|---|---|---|" + "---|" * len(SUMMARY_COLUMNS) + "---|---|---|",
    ]
    for key, cells in groups(rows).items():
        learner, features, grounding, n_states, exploration, budget, alpha = key
        if learner in UNGROUNDED:
            grounding, n_states = "—", "—"
        if learner in ON_LINE:
            exploration = "on-line"
        stats = [_cell(mean_ci([c[column] for c in cells])) for column, _ in SUMMARY_COLUMNS]
        median = float(np.median([c["r_bar"] for c in cells]))
        within = int(np.sum(relative_regrets(cells) <= TOLERANCE))
        thresholds = sum(bool(c["is_threshold"]) for c in cells)
        lines.append(
            f"| {learner} | {features} | {grounding} | {n_states} | {exploration} | {budget} | "
            f"{alpha:g} | {len(cells)} | " + " | ".join(stats) + f" | {median:.3f} | "
            f"{within}/{len(cells)} | {thresholds}/{len(cells)} |"
        )
    return "\n".join(lines) + "\n"


def _cell(stat: tuple[float, float, float]) -> str:
    mean, low, high = stat
    if math.isnan(mean):
        return "—"
    if math.isnan(low):
        return f"{mean:.3f}"
    return f"{mean:.3f} [{low:.3f}, {high:.3f}]"


def write_figures(rows: Sequence[dict[str, Any]], out: Path) -> list[Path]:
    """The study's figures: R̄ (mean and 95 % CI over seeds) against α, against exploration
    (the learning curve), against N_s, and k-means against the uniform grid on H̄ alone. Each
    line is one configuration varying along the figure's axis alone; a figure without such a
    line is not drawn."""
    figures = [
        ("fig_r_bar_vs_alpha.png", "alpha", "α", lambda key: True),
        (
            "fig_learning_curve.png",
            "budget",
            "exploration (runs of a probing run's length)",
            lambda key: True,
        ),
        ("fig_r_bar_vs_n_states.png", "n_states", "N_s", lambda key: True),
        ("fig_kmeans_vs_uniform.png", "n_states", "N_s", lambda key: key[1] == "h_bar"),
    ]
    written = []
    for name, axis, label, keep in figures:
        if _line_figure(rows, axis, label, keep, out / name):
            written.append(out / name)
    return written


def _line_figure(
    rows: Sequence[dict[str, Any]],
    axis: str,
    label: str,
    keep: Callable[[tuple], bool],
    path: Path,
) -> bool:
    """R̄ against `axis`, one line (with its CI band) per group of ≥ 2 points."""
    index = CONFIG_COLUMNS.index(axis)
    lines: dict[tuple, list[tuple[float, tuple[float, float, float]]]] = {}
    for key, cells in groups(rows).items():
        if keep(key):
            line = (*key[:index], *key[index + 1 :])
            lines.setdefault(line, []).append((key[index], mean_ci([c["r_bar"] for c in cells])))
    lines = {k: sorted(v) for k, v in lines.items() if len(v) >= 2}
    if not lines:
        return False
    fig = Figure(figsize=(7, 4.5))
    ax = fig.subplots()
    for key, points in lines.items():
        xs = np.array([p[0] for p in points], dtype=float)
        means = np.array([p[1][0] for p in points])
        low = np.array([p[1][1] for p in points])
        high = np.array([p[1][2] for p in points])
        others = [c for c in CONFIG_COLUMNS if c != axis]
        name = ", ".join(f"{c}={v}" for c, v in zip(others, key, strict=True))
        (line,) = ax.plot(xs, means, marker="o", label=name)
        if np.all(np.isfinite(low)):
            ax.fill_between(xs, low, high, color=line.get_color(), alpha=0.15)
    ax.set(xlabel=label, ylabel="R̄ (px per revolution)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return True
