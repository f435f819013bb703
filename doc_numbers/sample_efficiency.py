"""The sample-efficiency study's numbers (docs/sample_efficiency.md), from its committed tasks
(`tasks/`, one JSON file per finished task) and the cells `gyre study --finished-only` computed
from them (`cells.csv`, `oracle.csv`): a learner's curve is reported once every seed of it is
done. The learners' tuning is read from the committed searches (`tuning/LEARNER.json`)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from app.experiments.study import OracleTask, StudyStore, Task, finished_tasks, tasks_of
from app.experiments.study_curves_report import (
    REVOLUTION_S,
    curves,
    experience_to_within,
)
from app.experiments.study_grid import Config, Grid
from app.experiments.study_report import TOLERANCE, mean_ci, relative_regrets
from doc_numbers.registry import exists, floats, renderer
from doc_numbers.study import FEATURE_WORDS, ci, read_rows, verdict

LEARNER_WORDS = {
    "model_based": "model-based",
    "fitted_q": "fitted Q iteration",
    "q_learning": "tabular differential Q-learning",
    "tile_q": "tile-coded differential Q-learning",
    "ppo": "PPO (Stable-Baselines3)",
}
# Whose data a batch learner (model-based, fitted Q) learns from; the on-line learners explore
# ε-greedily (PPO: by its stochastic policy) as they learn.
DATA_WORDS = {
    "probing": "the probing schedule's data",
    "random": "random actions' data",
    "epsilon_greedy": "the tabular Q-learner's ε-greedy experience",
}
BATCH_LEARNERS = ("model_based", "fitted_q")
# The paper's learner as a curve (learner, features, grounding, N_s, exploration).
PAPER_LINE = ("model_based", "h_bar", "kmeans", 10, "probing")


def learner_label(key: tuple) -> str:
    """A curve (learner, features, grounding, N_s, exploration) in words."""
    learner, features, grounding, n_states, exploration = key
    words = " + ".join(FEATURE_WORDS[f] for f in features.split("+"))
    if learner in ("model_based", "q_learning"):
        words += f" ({grounding}, N_s = {n_states})"
    label = f"{LEARNER_WORDS[learner]}, {words}"
    if learner in BATCH_LEARNERS:
        label += f", on {DATA_WORDS[exploration]}"
    return label + " (the paper's)" * (key == PAPER_LINE)


def robot_time(revolutions: int) -> str:
    """Revolutions as robot time at 0.72 s a revolution."""
    seconds = revolutions * REVOLUTION_S
    return f"{seconds / 60:.1f} min" if seconds < 3600 else f"{seconds / 3600:.1f} h"


@renderer("sample_efficiency.robot_time")
def robot_time_of(path: Path, revolutions: str) -> str:
    exists(path)
    n = int(floats(revolutions)[0])
    return f"{n:,} revolutions ({robot_time(n)} of robot time at {REVOLUTION_S} s per revolution)"


@renderer("sample_efficiency.progress")
def progress(directory: Path) -> str:
    """How much of the study directory's grid is done: tasks, their CPU time, and the learners
    whose every seed is done (those the tables report)."""
    tasks, store = _study(directory)
    done = [task for task in tasks if store.done(task)]
    cpu_s = sum(row["cpu_seconds"] for task in done for row in store.rows(task))
    configs = {task.config for task in tasks if not isinstance(task, OracleTask)}
    reported = _reported(tasks, store)
    return (
        f"{len(done)} of its {len(tasks)} tasks are done ({cpu_s / 3600:.1f} CPU-hours), and "
        f"{len(reported)} of its {len(configs)} learner configurations have every seed"
    )


def _study(directory: Path) -> tuple[list[Task], StudyStore]:
    """A committed study's tasks and the store of those finished."""
    grid = Grid.model_validate(json.loads(exists(directory / "grid.json").read_text()))
    return tasks_of(grid), StudyStore(directory)


def _reported(tasks: list[Task], store: StudyStore) -> set[Config]:
    """The learner configurations whose every seed is done (those the tables report)."""
    return {t.config for t in finished_tasks(tasks, store) if not isinstance(t, OracleTask)}


@renderer("sample_efficiency.best")
def best(path: Path, alpha: str) -> str:
    """The best fixed threshold's R̄ at α, the mean over seeds (oracle.csv)."""
    at = floats(alpha)[0]
    by_seed: dict[int, float] = {}
    for row in read_rows(path):
        r_bar = row["h_bar"] - at * row["c_bar"]
        by_seed[row["seed"]] = max(by_seed.get(row["seed"], -math.inf), r_bar)
    return f"{np.mean(list(by_seed.values())):.2f}"


@renderer("sample_efficiency.curves")
def curve_table(path: Path, alpha: str, snapshots: str) -> str:
    """Per learner at α: the experience it needs to come within 3 % on the mean relative regret
    over seeds, R̄ at some snapshots with its 95 % CI, and at its most experience the median
    relative regret and the seeds within 3 % (outcomes can be bimodal: a mean hides them)."""
    at = floats(alpha)[0]
    shown = [int(s) for s in floats(snapshots)]
    lines = [
        f"| learner | seeds | revolutions to within {TOLERANCE:.0%} | robot time | "
        + " | ".join(f"R̄ at {s:,} [95 % CI]" for s in shown)
        + f" | at the most experience: median regret, seeds within {TOLERANCE:.0%} |",
        "|---|---|---|---|" + "---|" * len(shown) + "---|",
    ]
    for key, points in sorted(curves(read_rows(path), at).items(), key=_order):
        reached = experience_to_within(points)
        most = max(points)
        regrets = relative_regrets(points[most])
        when = f"not within {most:,}" if reached is None else f"**{reached:,}**"
        robot = "—" if reached is None else robot_time(reached)
        values = [
            ci(mean_ci([c["r_bar"] for c in sorted(points[s], key=lambda c: c["seed"])]))
            if s in points
            else "—"
            for s in shown
        ]
        lines.append(
            f"| {learner_label(key)} | {len(regrets)} | {when} | {robot} | "
            + " | ".join(values)
            + f" | {_percent(np.median(regrets))}, {np.sum(regrets <= TOLERANCE)} of "
            f"{len(regrets)} |"
        )
    if len(lines) == 2:
        return "No learner has every seed done yet."
    return "\n".join(lines)


@renderer("sample_efficiency.needs")
def needs(path: Path, learner: str, data: str = "") -> str:
    """One learner's answer in words at each α: the experience from which it is within 3 % on the
    mean over seeds, and at its most experience the seeds within and the median regret. `data`
    names a batch learner's data; an on-line learner has one curve."""
    rows = read_rows(path)
    answers, outcomes = [], []
    for alpha in _alphas(rows):
        found = [
            points
            for (name, *_, exploration), points in curves(rows, alpha).items()
            if name == learner and (not data or exploration == data)
        ]
        if len(found) != 1:
            raise ValueError(f"{len(found)} curves of {learner} {data} at alpha {alpha:g}")
        points = found[0]
        reached, most = experience_to_within(points), max(points)
        regrets = relative_regrets(points[most])
        answers.append(
            f"not within {most:,} revolutions at α = {alpha:g}"
            if reached is None
            else f"from {reached:,} revolutions ({robot_time(reached)}) at α = {alpha:g}"
        )
        outcomes.append(
            f"{np.sum(regrets <= TOLERANCE)} of {len(regrets)} seeds within with {most:,} at "
            f"α = {alpha:g} (median regret {_percent(np.median(regrets))})"
        )
    return f"within {TOLERANCE:.0%} {' and '.join(answers)}; " + ", ".join(outcomes)


@renderer("sample_efficiency.beats")
def beats(path: Path) -> str:
    """The learners that beat the best fixed threshold at their most experience, per α: those
    whose regret (its R̄ − theirs, paired by seed) has a 95 % CI below 0."""
    rows = read_rows(path)
    sentences = []
    for alpha in _alphas(rows):
        winners = []
        for key, points in sorted(curves(rows, alpha).items(), key=_order):
            most = max(points)
            cells = sorted(points[most], key=lambda c: c["seed"])
            regret = mean_ci([c["regret"] for c in cells])
            if regret[2] < 0:
                winners.append(f"{learner_label(key)} with {most:,} (regret {ci(regret, 3)} px)")
        names = "; ".join(winners) if winners else "no learner"
        sentences.append(f"at α = {alpha:g}, {names}")
    return ". ".join(s[0].upper() + s[1:] for s in sentences)


# Who learns from exactly the model-based learner's revolutions of each data: fitted Q from the
# batch data, the tabular Q-learner from its own run (the same seed, α and settings).
SAME_DATA_RIVALS = {"probing": "fitted_q", "random": "fitted_q", "epsilon_greedy": "q_learning"}


@renderer("sample_efficiency.same_data")
def same_data(path: Path, snapshots: str) -> str:
    """The model-based learner on H̄ against the learner that has exactly its revolutions: fitted
    Q iteration on the probing schedule's and random actions' data, the tabular Q-learner on its
    own ε-greedy experience. The mean over seeds of R̄(model-based) − R̄(the other), paired by
    seed (the same data and the same evaluation rig), with its 95 % CI and who it favours, at
    each snapshot both reached."""
    rows = read_rows(path)
    shown = [int(s) for s in floats(snapshots)]
    lines = [
        "| data | against | α | " + " | ".join(f"at {s:,}" for s in shown) + " |",
        "|---|---|---|" + "---|" * len(shown),
    ]
    by_alpha = {alpha: curves(rows, alpha) for alpha in _alphas(rows)}
    for exploration, rival in SAME_DATA_RIVALS.items():
        for alpha, lines_of in by_alpha.items():
            model = lines_of.get((*PAPER_LINE[:4], exploration))
            other = _line_of(lines_of, rival, exploration)
            if model is None or other is None:
                continue
            cells = [
                _won(_paired(model[s], other[s]), rival) if s in model and s in other else "—"
                for s in shown
            ]
            lines.append(
                f"| {DATA_WORDS[exploration]} | {LEARNER_WORDS[rival]} | {alpha:g} | "
                + " | ".join(cells)
                + " |"
            )
    if len(lines) == 2:
        return "No learner has every seed done on the model-based learner's data yet."
    return "\n".join(lines)


def _line_of(lines_of: dict[tuple, dict], learner: str, exploration: str) -> dict | None:
    """The rival's curve on H̄ with the paper's grounding: on `exploration`'s data if it is a
    batch learner, else its own (an on-line learner's cells name the grid's exploration)."""
    for (name, *grounded, data), line in lines_of.items():
        same = learner not in BATCH_LEARNERS or data == exploration
        if name == learner and tuple(grounded) == PAPER_LINE[1:4] and same:
            return line
    return None


def _won(difference: tuple[float, float, float], rival: str) -> str:
    """A paired difference with its CI and who it favours (a tie where the CI holds 0)."""
    short = {"fitted_q": "fitted Q", "q_learning": "Q-learning"}[rival]
    winner = {"better": "model-based", "worse": short, "tie": "tie"}[verdict(difference)]
    return f"{ci(difference)} ({winner})"


def _paired(one: list[dict], other: list[dict]) -> tuple[float, float, float]:
    """The mean over common seeds of one's R̄ − the other's, with its CI."""
    theirs = {cell["seed"]: cell["r_bar"] for cell in other}
    return mean_ci([c["r_bar"] - theirs[c["seed"]] for c in sorted(one, key=lambda c: c["seed"])])


def _alphas(rows: list[dict]) -> list[float]:
    return sorted({row["alpha"] for row in rows})


def _percent(share: float) -> str:
    """A signed percentage to one decimal, never "-0.0%"."""
    text = f"{share:+.1%}"
    return text if float(text.rstrip("%")) != 0 else "0.0%"


def _order(item: tuple[tuple, dict]) -> tuple:
    learner, features, _, _, exploration = item[0]
    return (
        list(LEARNER_WORDS).index(learner),
        features.count("+"),
        features,
        list(DATA_WORDS).index(exploration) if exploration in DATA_WORDS else 0,
    )


TUNED_WORDS = {name: LEARNER_WORDS[name] for name in ("fitted_q", "q_learning", "tile_q", "ppo")}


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
