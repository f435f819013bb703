"""The paper's figures 2–4 drawn with matplotlib from recorded transitions and evaluations."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from app.learning import TransitionSet

if TYPE_CHECKING:
    from matplotlib.figure import Figure

ALPHA_AXIS = np.linspace(0.0, 2.5, 26)
# Distinct dashes, so that two policies that coincide both stay visible.
LINE_STYLES = ("-", "--", "-.", ":", "-", "--")


def new_figure(figsize: tuple[float, float]) -> Figure:
    """A matplotlib Figure; matplotlib is imported on the first one, not with the CLI (every
    `gyre` command, and the server's fit worker process, imports this module)."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize)


def transitions_figure(transitions: TransitionSet, path: Path) -> None:
    """Figure 2: H̄ before against H̄ after; a0 as 'o', a1 as '+', and the diagonal."""
    usable = transitions.usable()
    before, after = transitions.start[usable, 0], transitions.features[usable, 0]
    action = transitions.action[usable]
    fig = new_figure(figsize=(5.5, 5))
    ax = fig.subplots()
    ax.scatter(
        before[action == 0],
        after[action == 0],
        marker="o",
        facecolors="none",
        edgecolors="tab:blue",
        s=18,
        label="a0",
    )
    ax.scatter(before[action == 1], after[action == 1], marker="+", c="tab:red", s=28, label="a1")
    top = float(max(before.max(), after.max())) * 1.05
    ax.plot([0, top], [0, top], "k-", lw=1)
    ax.set(
        xlabel="H̄ before (px)",
        ylabel="H̄ after (px)",
        xlim=(0, top),
        ylim=(0, top),
        title="Observed transitions (exploration)",
    )
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def performance_figure(measured: Mapping[str, tuple[float, float]], path: Path) -> None:
    """Figure 3: R̄ = H̄ − α·C̄ against α for each policy, from its measured (H̄, C̄)."""
    fig = new_figure(figsize=(6, 4.5))
    ax = fig.subplots()
    for (label, (h_bar, c_bar)), style in zip(measured.items(), LINE_STYLES, strict=False):
        ax.plot(ALPHA_AXIS, h_bar - ALPHA_AXIS * c_bar, style, label=label)
    ax.set(
        xlabel="cost multiplier α",
        ylabel="R̄ = H̄ − αC̄ (px)",
        title="Performance under varying cost multipliers",
    )
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def trace_figure(
    frame_h: np.ndarray, frame_action: np.ndarray, period_s: float, path: Path
) -> None:
    """Figure 4: measured H per frame and the control signal (a1 = 1) beneath it."""
    t = np.arange(len(frame_h)) * period_s
    fig = new_figure(figsize=(8, 4.5))
    top, bottom = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    top.plot(t, frame_h, "k-", lw=0.8)
    top.set(ylabel="H (px)", title="Height and control under the α = 1 policy")
    bottom.step(t, frame_action, where="post", color="tab:red")
    bottom.set(xlabel="time (s)", ylabel="action", yticks=[0, 1], yticklabels=["a0", "a1"])
    fig.tight_layout()
    fig.savefig(path, dpi=120)
