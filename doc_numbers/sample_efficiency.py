"""The sample-efficiency study's numbers (docs/sample_efficiency.md), from the summary.md it
wrote: its per-seed cells were not committed, so its means and CIs are taken as the summary
gives them and cannot be recomputed here. The learners' tuning for its rerun is read from the
committed searches (`tuning/LEARNER.json`)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

from app.experiments.study_curves_report import REVOLUTION_S
from doc_numbers.registry import exists, floats, renderer

LEARNERS = {
    ("model_based", "h_bar"): "model-based, H̄ (the paper's)",
    ("model_based", "h_bar+phase"): "model-based, H̄ + phase",
    ("model_based", "h_bar+prev_action"): "model-based, H̄ + previous action (product grounding)",
    ("ppo", "h_bar+h_std"): "PPO (Stable-Baselines3), (H̄, h_std)",
    ("q_learning", "h_bar"): "tabular differential Q-learning, H̄ (k-means, N_s = 10)",
    ("tile_q", "h_bar+h_std"): "tile-coded differential Q-learning, (H̄, h_std)",
}
# A learner as the summary's second table names it: "model_based (h_bar, kmeans, N_s=10)".
LABEL = re.compile(r"^(\w+) \(([^,)]+)")
CELL = re.compile(r"^(?P<mean>-?[\d.]+)(?: \[(?P<low>-?[\d.]+), (?P<high>-?[\d.]+)\])?$")


def _table(text: str) -> list[dict[str, str]]:
    """The first Markdown table of `text` as dicts of its header's names."""
    lines = [line for line in text.splitlines() if line.startswith("| ")]
    header, *rows = ([cell.strip() for cell in line.strip("|").split(" | ")] for line in lines)
    return [dict(zip(header, row, strict=True)) for row in rows if len(row) == len(header)]


def summary_rows(path: Path) -> list[dict[str, str]]:
    """The summary's main table (each learner's cells by snapshot and α)."""
    text = exists(path).read_text()
    return _table(text[: text.index("## Experience to come within")])


def within_rows(path: Path) -> list[dict[str, str]]:
    """The summary's table of experience to within 3 % (its second table)."""
    text = exists(path).read_text()
    return _table(text[text.index("## Experience to come within") :])


def _cell(text: str) -> str:
    """A summary cell "m [l, h]" to two decimals."""
    match = CELL.match(text)
    if match is None:
        return text
    values = [float(v) for v in match.groups() if v is not None]
    return f"{values[0]:.2f}" + (f" [{values[1]:.2f}, {values[2]:.2f}]" if len(values) == 3 else "")


@renderer("sample_efficiency.table")
def table(path: Path, alpha: str, snapshots: str) -> str:
    """Per learner at α: revolutions to within 3 %, robot time, and R̄ at some snapshots."""
    at = floats(alpha)[0]
    shown = [int(s) for s in floats(snapshots)]
    rows = [r for r in summary_rows(path) if float(r["α"]) == at]
    within = {(r["learner"], r["α"]): r for r in within_rows(path)}
    lines = [
        "| learner | revolutions to within 3 % | robot time | "
        + " | ".join(f"R̄ at {s:,} [95 % CI]" for s in shown)
        + " |",
        "|---|---|---|" + "---|" * len(shown),
    ]
    for key, name in LEARNERS.items():
        cells = {int(r["budget"]): r["R̄"] for r in rows if (r["learner"], r["features"]) == key}
        if not cells:
            continue
        reached = next(
            w["revolutions to within 3%"]
            for (learner, a), w in within.items()
            if float(a) == at and LABEL.match(learner).groups() == key
        )
        robot = _robot_time(reached)
        values = [_cell(cells[s]) if s in cells else "—" for s in shown]
        reached = reached if reached.startswith("not") else f"**{reached}**"
        lines.append(f"| {name} | {reached} | {robot} | " + " | ".join(values) + " |")
    return "\n".join(lines)


def _robot_time(revolutions: str) -> str:
    if revolutions.startswith("not"):
        return "—"
    return robot_time(int(revolutions.replace(",", "")))


def robot_time(revolutions: int) -> str:
    """Revolutions as robot time at 0.72 s a revolution."""
    seconds = revolutions * REVOLUTION_S
    return f"{seconds / 60:.1f} min" if seconds < 3600 else f"{seconds / 3600:.1f} h"


@renderer("sample_efficiency.robot_time")
def robot_time_of(path: Path, revolutions: str) -> str:
    exists(path)
    n = int(floats(revolutions)[0])
    return f"{n:,} revolutions ({robot_time(n)} of robot time at {REVOLUTION_S} s per revolution)"


@renderer("sample_efficiency.best")
def best(path: Path, alpha: str) -> str:
    """The best fixed threshold's R̄ at α: the mean over the learner cells of R̄ + regret."""
    at = floats(alpha)[0]
    rows = [r for r in summary_rows(path) if float(r["α"]) == at and r["learner"] == "model_based"]
    row = rows[0]
    mean = lambda text: float(CELL.match(text)["mean"])  # noqa: E731
    return f"{mean(row['R̄']) + mean(row['regret']):.2f}"


TUNED_WORDS = {
    "fitted_q": "fitted Q iteration",
    "q_learning": "tabular differential Q-learning",
    "tile_q": "tile-coded differential Q-learning",
    "ppo": "PPO (Stable-Baselines3)",
}


@renderer("sample_efficiency.tuning")
def tuning(directory: Path) -> str:
    """Each learner's search: its trials and their CPU time, the defaults' score and the best's
    (the same score: mean R̄ over the tuning seeds and snapshots), and the best settings."""
    results = [json.loads(p.read_text()) for p in sorted(exists(directory).glob("*.json"))]
    lines = [
        "| learner | tuned on | trials | CPU time | score of the defaults | best score | "
        "best settings |",
        "|---|---|---|---|---|---|---|",
    ]
    for result in sorted(results, key=lambda r: list(TUNED_WORDS).index(r["learner"])):
        untuned = "—" if result["untuned"] is None else f"{result['untuned']['score']:.2f}"
        best = result["best"]
        settings = ", ".join(f"{k} {_setting(v)}" for k, v in best["settings"].items())
        if best["trial"] is None:
            settings = f"its defaults ({settings}): no trial scored higher"
        seeds = ", ".join(str(s) for s in result["seeds"])
        lines.append(
            f"| {TUNED_WORDS[result['learner']]} | seeds {seeds}, α = {result['alpha']:g}, "
            f"to {result['budget']:,} revolutions | {len(result['trials'])} | "
            f"{result['cpu_seconds'] / 60:.0f} CPU-min | {untuned} | "
            f"{best['score']:.2f} | {settings} |"
        )
    return "\n".join(lines)


def _setting(value: Any) -> str:
    return f"{value:.3g}" if isinstance(value, float) and math.isfinite(value) else str(value)
