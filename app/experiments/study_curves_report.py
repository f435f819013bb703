"""A snapshot grid's report: R̄ against revolutions of experience (log axis, robot time on a
second axis), and for each learner the experience it needs to come within 3 % of the best fixed
threshold."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter

from app.experiments.study_report import TOLERANCE, mean_ci, relative_regrets

REVOLUTION_S = 0.72
# The figure's axis spans the experiment's range even where a learner stopped short of it.
AXIS_REVOLUTIONS = (80, 125_000)
PAPER_REVOLUTIONS = 530
LINE_COLUMNS = ("learner", "features", "grounding", "n_states", "exploration")


def curves(rows: Sequence[dict[str, Any]], alpha: float) -> dict[tuple, dict[int, list[dict]]]:
    """Per learner (LINE_COLUMNS) at α: its cells by revolutions of experience."""
    found: dict[tuple, dict[int, list[dict]]] = {}
    for row in rows:
        if row["alpha"] == alpha:
            line = found.setdefault(tuple(row[c] for c in LINE_COLUMNS), {})
            line.setdefault(int(row["budget"]), []).append(row)
    return {key: dict(sorted(points.items())) for key, points in sorted(found.items())}


def relative_regret(cells: Sequence[dict[str, Any]]) -> float:
    """The mean over seeds of (R̄ of the best fixed threshold − R̄) / R̄ of that threshold."""
    return float(np.mean(relative_regrets(cells)))


def experience_to_within(points: dict[int, list[dict]], tolerance: float = TOLERANCE) -> int | None:
    """The least experience from which on the mean relative regret stays ≤ tolerance, or None."""
    reached = None
    for experience, cells in sorted(points.items(), reverse=True):
        if relative_regret(cells) > tolerance:
            break
        reached = experience
    return reached


def label(key: tuple) -> str:
    learner, features, grounding, n_states, exploration = key
    if learner == "model_based":
        return f"{learner} ({features}, {grounding}, N_s={n_states}, {exploration})"
    if learner == "q_learning":
        return f"{learner} ({features}, {grounding}, N_s={n_states})"
    if learner == "fitted_q":
        return f"{learner} ({features}, {exploration})"
    return f"{learner} ({features})"


def within_markdown(rows: Sequence[dict[str, Any]], alphas: Sequence[float]) -> str:
    """The table of revolutions (and robot time) each learner needs to come within 3 % on the
    mean over seeds, and at its most experience the mean and median relative regret and how
    many seeds are within (outcomes can be bimodal: a mean can hide them)."""
    lines = [
        f"| learner | α | seeds | revolutions to within {TOLERANCE:.0%} | robot time | "
        f"regret at the most experience | median regret | seeds within {TOLERANCE:.0%} |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for alpha in alphas:
        for key, points in curves(rows, alpha).items():
            reached = experience_to_within(points)
            most = max(points)
            regrets = relative_regrets(points[most])
            if reached is None:
                when, robot = f"not within {most:,}", "—"
            else:
                when, robot = f"{reached:,}", _duration(reached * REVOLUTION_S)
            lines.append(
                f"| {label(key)} | {alpha:g} | {len(regrets)} | {when} | {robot} | "
                f"{regrets.mean():+.1%} | {np.median(regrets):+.1%} | "
                f"{np.sum(regrets <= TOLERANCE)}/{len(regrets)} |"
            )
    return "\n".join(lines) + "\n"


def _duration(seconds: float) -> str:
    return f"{seconds / 60:.0f} min" if seconds < 3600 else f"{seconds / 3600:.1f} h"


def write_curve_figure(rows: Sequence[dict[str, Any]], alphas: Sequence[float], path: Path) -> Path:
    """R̄ (mean, 95 % bootstrap CI over seeds) against experience, one panel per α, with the
    best fixed threshold's mean R̄ and its 3 % band."""
    fig = Figure(figsize=(8, 4.5 * len(alphas)))
    axes = fig.subplots(len(alphas), 1, squeeze=False)[:, 0]
    for ax, alpha in zip(axes, alphas, strict=True):
        best = [c["best_r_bar"] for c in rows if c["alpha"] == alpha]
        for key, points in curves(rows, alpha).items():
            xs = np.array(list(points), dtype=float)
            stats = np.array([mean_ci([c["r_bar"] for c in cells]) for cells in points.values()])
            (line,) = ax.plot(xs, stats[:, 0], marker="o", label=label(key))
            if np.all(np.isfinite(stats[:, 1])):
                ax.fill_between(xs, stats[:, 1], stats[:, 2], color=line.get_color(), alpha=0.15)
        if best:
            level = float(np.mean(best))
            ax.axhline(level, color="black", ls="--", lw=1, label="best fixed threshold")
            ax.axhspan(level * (1 - TOLERANCE), level, color="grey", alpha=0.15, label="within 3 %")
        ax.axvline(PAPER_REVOLUTIONS, color="grey", ls=":", label="the paper's data (530 rev.)")
        ax.set_xscale("log")
        ax.set_xlim(*AXIS_REVOLUTIONS)
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:,.0f}"))
        ax.set(xlabel="revolutions of experience", ylabel=f"R̄ at α = {alpha:g} (px/revolution)")
        top = ax.secondary_xaxis(
            "top", functions=(lambda r: r * REVOLUTION_S / 3600, lambda h: h * 3600 / REVOLUTION_S)
        )
        top.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        top.set_xlabel("robot time (hours, 0.72 s per revolution)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path
