"""The default study's numbers and answers (docs/study.md, the README), from its committed
per-seed cells (`cells.csv`) and fixed thresholds (`oracle.csv`) in one directory.

Every comparison is paired by seed (the cells of a seed meet the same evaluation rig), with the
study's own 95 % bootstrap CI (app.experiments.study_report.mean_ci): a difference is a win or
a loss only where its CI excludes 0, else a tie.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.csv

from app.experiments.study_report import TOLERANCE, mean_ci, relative_regrets
from doc_numbers.registry import exists, floats, renderer

CONFIG = ("learner", "features", "grounding", "n_states", "exploration", "budget")
FEATURE_WORDS = {
    "h_bar": "H̄",
    "h_std": "h_std",
    "phase": "phase",
    "h_slope": "h_slope",
    "prev_action": "previous action",
}
EXPLORATION_WORDS = {
    "probing": "probing schedule",
    "random": "random actions",
    "optimistic": "optimistic",
}
UNDER = {
    "probing": "under the probing schedule",
    "random": "with random actions",
    "optimistic": "under optimistic exploration",
}
PAPER_BUDGET = 2

Key = tuple[str, str, str, int, str, int]


class Study:
    """The cells of a study directory by configuration, α and seed."""

    def __init__(self, directory: Path) -> None:
        self.rows = read_rows(directory / "cells.csv")
        self.oracle = read_rows(directory / "oracle.csv")
        self.cells: dict[Key, dict[float, dict[int, dict[str, Any]]]] = {}
        for row in self.rows:
            key = tuple(row[c] for c in CONFIG)
            self.cells.setdefault(key, {}).setdefault(row["alpha"], {})[row["seed"]] = row
        self.alphas = sorted({row["alpha"] for row in self.rows})

    def of(self, key: Key, alpha: float) -> dict[int, dict[str, Any]]:
        return self.cells.get(key, {}).get(alpha, {})

    def configs(self, **fixed: Any) -> list[Key]:
        """The configurations with these values, in a stable order."""
        found = [k for k in self.cells if all(k[CONFIG.index(c)] == v for c, v in fixed.items())]
        return sorted(found, key=_order)

    def stat(self, key: Key, alpha: float, measure: str) -> tuple[float, float, float]:
        cells = self.of(key, alpha)
        return mean_ci([cells[s][measure] for s in sorted(cells)])

    def paired(self, one: Key, other: Key, alpha: float, measure: str = "r_bar") -> tuple:
        """The mean over seeds of one's measure − the other's, with its CI (common seeds)."""
        a, b = self.of(one, alpha), self.of(other, alpha)
        seeds = sorted(set(a) & set(b))
        return mean_ci([a[s][measure] - b[s][measure] for s in seeds])

    def baseline(self, key: Key) -> Key | None:
        """The paper's learner under the same exploration and budget: H̄ alone with k-means, at
        N_s = 10 (or at the one N_s it was run at)."""
        learner, _, _, _, exploration, budget = key
        found = self.configs(
            learner=learner,
            features="h_bar",
            grounding="kmeans",
            exploration=exploration,
            budget=budget,
        )
        ten = [k for k in found if k[3] == 10]
        return ten[0] if ten else found[0] if len(found) == 1 else None


def read_rows(path: Path) -> list[dict[str, Any]]:
    """A committed CSV artifact's rows (cells.csv, oracle.csv) as dicts."""
    return pyarrow.csv.read_csv(exists(path)).to_pylist()


def _order(key: Key) -> tuple:
    learner, features, grounding, n_states, exploration, budget = key
    return (
        learner,
        features.count("+"),
        features,
        grounding,
        n_states,
        list(EXPLORATION_WORDS).index(exploration),
        budget,
    )


def features_label(key: Key) -> str:
    _, features, grounding, n_states, _, _ = key
    words = " + ".join(FEATURE_WORDS[f] for f in _groups(features))
    return f"{words} ({grounding}, N_s = {n_states})"


def _groups(features: str) -> list[str]:
    """The feature names of a cell's "features" column (its columns' groups)."""
    names = features.split("+")
    return [n for n in FEATURE_WORDS if n in names or (n == "phase" and "phase_cos" in names)]


def ci(stat: tuple[float, float, float], digits: int = 2) -> str:
    """ "mean [low, high]" (the mean alone where there is no CI); never "-0.00"."""
    mean, low, high = (_number(v, digits) for v in stat)
    return mean if math.isnan(stat[1]) else f"{mean} [{low}, {high}]"


def _number(value: float, digits: int) -> str:
    text = f"{value:.{digits}f}"
    return text.lstrip("-") if float(text) == 0 else text


def verdict(difference: tuple[float, float, float], more_is_better: bool = True) -> str:
    """ "better", "worse" or "tie" for a paired difference (one − other) and its CI."""
    mean, low, high = difference
    if low > 0 or (math.isnan(low) and mean > 0):
        return "better" if more_is_better else "worse"
    if high < 0 or (math.isnan(high) and mean < 0):
        return "worse" if more_is_better else "better"
    return "tie"


def _alpha(alpha: float) -> str:
    return f"α = {alpha:g}"


NOT_YET = "No cell of this table has every seed done: the study was stopped before them."


def _table(lines: list[str]) -> str:
    """A Markdown table, or NOT_YET where it has no row."""
    return "\n".join(lines) if len(lines) > 2 else NOT_YET


def _within(study: Study, key: Key, alpha: float) -> bool:
    """Whether the mean relative regret over seeds is within 3 % of the best fixed threshold."""
    cells = study.of(key, alpha).values()
    return float(np.mean(relative_regrets(list(cells)))) <= TOLERANCE


@renderer("study.yardstick")
def yardstick(directory: Path) -> str:
    """The best fixed threshold per α over the seeds: its θ, R̄, H̄ and C̄."""
    study = Study(directory)
    parts = []
    for alpha in study.alphas:
        best = _best_thresholds(study.oracle, alpha)
        thetas = sorted({row["theta"] for row in best})
        r_bars = [row["h_bar"] - alpha * row["c_bar"] for row in best]
        where = (
            f"θ = {thetas[0]:g} px on every seed"
            if len(thetas) == 1
            else "θ ∈ {" + ", ".join(f"{t:g}" for t in thetas) + "} px, by seed"
        )
        h_bar, c_bar = (np.mean([row[m] for row in best]) for m in ("h_bar", "c_bar"))
        parts.append(
            f"at {_alpha(alpha)} {where}, **R̄ {np.mean(r_bars):.2f}** (H̄ {h_bar:.2f}, "
            f"C̄ {c_bar:.2f}; the seeds within {np.ptp(r_bars):.2f} px)"
        )
    return "; ".join(parts)


def _best_thresholds(oracle: Sequence[dict[str, Any]], alpha: float) -> list[dict[str, Any]]:
    by_seed: dict[int, list[dict[str, Any]]] = {}
    for row in oracle:
        by_seed.setdefault(row["seed"], []).append(row)
    return [
        max(rows, key=lambda r: r["h_bar"] - alpha * r["c_bar"])
        for _, rows in sorted(by_seed.items())
    ]


@renderer("study.grounding")
def grounding_table(directory: Path) -> str:
    """Q1: k-means against the uniform grid on H̄ alone, at each N_s both were run at."""
    study = Study(directory)
    lines = [
        "| N_s | α | k-means R̄ | uniform grid R̄ | k-means − uniform | k-means is |",
        "|---|---|---|---|---|---|",
    ]
    for key in study.configs(features="h_bar", grounding="kmeans", exploration="probing"):
        if key[5] != PAPER_BUDGET:
            continue
        uniform = (*key[:2], "uniform", *key[3:])
        if uniform not in study.cells:
            continue
        for alpha in study.alphas:
            difference = study.paired(key, uniform, alpha)
            lines.append(
                f"| {key[3]} | {alpha:g} | {ci(study.stat(key, alpha, 'r_bar'))} | "
                f"{ci(study.stat(uniform, alpha, 'r_bar'))} | {ci(difference)} | "
                f"{verdict(difference)} |"
            )
    return _table(lines)


def exploration_keys(study: Study) -> list[Key]:
    """The configurations at the paper's budget that were run under more than one exploration
    scheme (the exploration axis), in order."""
    schemes: dict[tuple, set[str]] = {}
    for key in study.cells:
        if key[5] == PAPER_BUDGET:
            schemes.setdefault((*key[:4], key[5]), set()).add(key[4])
    return [k for k in study.configs(budget=PAPER_BUDGET) if len(schemes[(*k[:4], k[5])]) > 1]


@renderer("study.features")
def features_table(directory: Path) -> str:
    """Q2 and Q6: each feature set under each exploration at the paper's budget, against H̄
    alone under the same exploration."""
    study = Study(directory)
    a1, a2 = study.alphas[0], study.alphas[-1]
    lines = [
        f"| state | exploration | R̄ at {_alpha(a1)} | R̄ at {_alpha(a2)} | C̄ at {_alpha(a2)} | "
        f"\\|R̂ − R̄\\|/R̄ at {_alpha(a1)} | against H̄ alone, same exploration |",
        "|---|---|---|---|---|---|---|",
    ]
    for key in exploration_keys(study):
        base = study.baseline(key)
        if base is None or key == base:
            against = "—"
        else:
            against = "; ".join(
                f"{verdict(study.paired(key, base, alpha))} at {alpha:g}" for alpha in study.alphas
            )
        lines.append(
            f"| {features_label(key)} | {EXPLORATION_WORDS[key[4]]} | "
            f"{ci(study.stat(key, a1, 'r_bar'))} | {ci(study.stat(key, a2, 'r_bar'))} | "
            f"{ci(study.stat(key, a2, 'c_bar'))} | {ci(study.stat(key, a1, 'r_hat_error'), 3)} | "
            f"{against} |"
        )
    return _table(lines)


@renderer("study.budgets")
def budgets_table(directory: Path) -> str:
    """Q3: the configurations run at several budgets: R̄ and whether within 3 % of the best
    fixed threshold (the mean relative regret over seeds)."""
    study = Study(directory)
    lines = [
        "| state | exploration | runs (revolutions) | "
        + " | ".join(f"R̄ at {_alpha(a)} (within 3 %?)" for a in study.alphas)
        + " |",
        "|---|---|---|" + "---|" * len(study.alphas),
    ]
    budgets: dict[tuple, set[int]] = {}
    for key in study.cells:
        budgets.setdefault(key[:5], set()).add(key[5])
    for key in study.configs():
        if len(budgets[key[:5]]) < 2:
            continue
        revolutions = next(iter(study.of(key, study.alphas[0]).values()))["transitions"]
        stats = [
            f"{ci(study.stat(key, a, 'r_bar'))} ({'yes' if _within(study, key, a) else 'no'})"
            for a in study.alphas
        ]
        lines.append(
            f"| {features_label(key)} | {EXPLORATION_WORDS[key[4]]} | {key[5]} (≈ {revolutions}) "
            f"| " + " | ".join(stats) + " |"
        )
    return _table(lines)


@renderer("study.orbit")
def orbit_table(directory: Path) -> str:
    """Q4: at α = 2 against α = 1, the orbit each configuration of the exploration axis holds."""
    study = Study(directory)
    a1, a2 = study.alphas[0], study.alphas[-1]
    lines = [
        f"| state | exploration | H̄ at {a1:g} → {a2:g} | C̄ at {a1:g} → {a2:g} | "
        f"C̄ at {a2:g} − at {a1:g} | regret at {_alpha(a2)} |",
        "|---|---|---|---|---|---|",
    ]
    for key in exploration_keys(study):
        change = _cost_change(study, key)
        lines.append(
            f"| {features_label(key)} | {EXPLORATION_WORDS[key[4]]} | "
            f"{study.stat(key, a1, 'h_bar')[0]:.2f} → {study.stat(key, a2, 'h_bar')[0]:.2f} | "
            f"{study.stat(key, a1, 'c_bar')[0]:.2f} → {study.stat(key, a2, 'c_bar')[0]:.2f} | "
            f"{ci(change)} | {ci(study.stat(key, a2, 'regret'))} |"
        )
    return _table(lines)


def _cost_change(study: Study, key: Key) -> tuple[float, float, float]:
    """C̄ at the largest α − C̄ at the smallest, paired by seed."""
    low, high = study.of(key, study.alphas[0]), study.of(key, study.alphas[-1])
    return mean_ci([high[s]["c_bar"] - low[s]["c_bar"] for s in sorted(set(low) & set(high))])


@renderer("study.n_states")
def n_states_table(directory: Path) -> str:
    """Q5: R̄ against N_s for each configuration run at several N_s."""
    study = Study(directory)
    counts: dict[tuple, set[int]] = {}
    for key in study.cells:
        counts.setdefault((*key[:3], *key[4:]), set()).add(key[3])
    lines = [
        "| state | N_s | " + " | ".join(f"R̄ at {_alpha(a)}" for a in study.alphas) + " |",
        "|---|---|" + "---|" * len(study.alphas),
    ]
    for key in study.configs(exploration="probing", budget=PAPER_BUDGET):
        if len(counts[(*key[:3], *key[4:])]) < 3:
            continue
        words = " + ".join(FEATURE_WORDS[f] for f in _groups(key[1]))
        stats = [ci(study.stat(key, a, "r_bar")) for a in study.alphas]
        lines.append(f"| {words} ({key[2]}) | {key[3]} | " + " | ".join(stats) + " |")
    return _table(lines)


@renderer("study.best")
def best_sentence(directory: Path, alpha: str) -> str:
    """Whether any configuration beats the best fixed threshold at α (its regret's CI below 0),
    and which came closest."""
    study = Study(directory)
    at = floats(alpha)[0]
    regrets = {key: study.stat(key, at, "regret") for key in study.configs()}
    winners = [k for k, r in regrets.items() if r[2] < 0]
    closest = min(regrets, key=lambda k: regrets[k][0])
    if winners:
        names = "; ".join(f"{_config_words(k)} (regret {ci(regrets[k], 3)} px)" for k in winners)
        return f"**Met** at {_alpha(at)} by {names}."
    low = regrets[closest][1]
    standing = "level with the threshold within its CI" if low <= 0 else "short of the threshold"
    return (
        f"**Not met** at {_alpha(at)}: no configuration's regret has its CI below 0. The "
        f"closest is {_config_words(closest)}, {standing} (regret {ci(regrets[closest], 3)} px)."
    )


def _config_words(key: Key) -> str:
    return f"{features_label(key)} {UNDER[key[4]]}, {key[5]} runs"


@renderer("study.cost")
def cost_sentence(directory: Path) -> str:
    """What the study cost: its tasks' CPU time (time.process_time of each task's process),
    and how much of its grid (settings.json) the cells hold."""
    study = Study(directory)
    planned = json.loads(exists(directory / "settings.json").read_text())["cells"]
    cells = sum(row["cpu_seconds"] for row in study.rows)
    oracle = sum(row["cpu_seconds"] for row in study.oracle)
    tasks = len({(tuple(r[c] for c in CONFIG), r["seed"]) for r in study.rows})
    done = (
        "every cell of the grid"
        if len(study.rows) == planned
        else f"{len(study.rows)} of the grid's {planned} cells (the study was stopped early)"
    )
    return (
        f"{done}: {len(study.oracle)} threshold evaluations ({oracle / 60:.1f} CPU-minutes) and "
        f"{tasks} configuration–seed tasks ({cells / 60:.1f} CPU-minutes), "
        f"**{(cells + oracle) / 60:.0f} CPU-minutes** in all"
    )


@renderer("study.verdicts")
def verdicts(directory: Path, which: str = "grounding+features+orbit") -> str:
    """The answers in one sentence per question: `which` of grounding, features, orbit."""
    study = Study(directory)
    sentences = {
        "grounding": _grounding_verdict,
        "features": _features_verdict,
        "orbit": _orbit_verdict,
    }
    return " ".join(s for s in (sentences[w](study) for w in which.split("+")) if s)


def _grounding_verdict(study: Study) -> str:
    outcomes: dict[str, list[int]] = {}
    for key in study.configs(features="h_bar", grounding="kmeans", exploration="probing"):
        uniform = (*key[:2], "uniform", *key[3:])
        if key[5] != PAPER_BUDGET or uniform not in study.cells:
            continue
        results = [verdict(study.paired(key, uniform, a)) for a in study.alphas]
        name = (
            results[0]
            if len(set(results)) == 1
            else ", ".join(f"{r} at α = {a:g}" for r, a in zip(results, study.alphas, strict=True))
        )
        outcomes.setdefault(name, []).append(key[3])
    if not outcomes:
        return ""
    parts = [f"{_word(v, 'the uniform grid')} at N_s = {_and(n)}" for v, n in outcomes.items()]
    return f"K-means grounding {_and(parts)} (R̄ paired over seeds, at every α unless named)."


def _features_verdict(study: Study) -> str:
    parts = []
    for exploration in EXPLORATION_WORDS:
        keys = [k for k in exploration_keys(study) if k[4] == exploration]
        rivals = [k for k in keys if study.baseline(k) not in (None, k)]
        if not rivals:
            continue
        groups: dict[str, list[Key]] = {}
        for key in rivals:
            outcomes = [verdict(study.paired(key, study.baseline(key), a)) for a in study.alphas]
            name = (
                outcomes[0]
                if len(set(outcomes)) == 1
                else ", ".join(f"{o} at {a:g}" for o, a in zip(outcomes, study.alphas, strict=True))
            )
            groups.setdefault(name, []).append(key)
        words = [f"{_names(keys)} {_outcome(name, len(keys))}" for name, keys in groups.items()]
        parts.append(f"{UNDER[exploration]}, {_and(words)}")
    if not parts:
        return ""
    return (
        "Against H̄ alone under the same exploration at the paper's budget (R̄ at "
        f"α = {_and(f'{a:g}' for a in study.alphas)}, paired over seeds): {'; '.join(parts)}."
    )


def _outcome(name: str, count: int) -> str:
    verb = {"better": "beat", "worse": "lose to", "tie": "tie"}.get(name)
    if verb is None:
        return f"{'is' if count == 1 else 'are'} mixed ({name})"
    if count == 1:
        verb = {"beat": "beats", "lose to": "loses to", "tie": "ties"}[verb]
    return f"{verb} it"


def _orbit_verdict(study: Study) -> str:
    cheaper = [k for k in exploration_keys(study) if _cost_change(study, k)[2] < 0]
    if not cheaper:
        return (
            f"No configuration holds a cheaper orbit at {_alpha(study.alphas[-1])} than at "
            f"{_alpha(study.alphas[0])}."
        )
    worse = [k for k in cheaper if study.stat(k, study.alphas[-1], "regret")[1] > 0]
    return (
        f"At {_alpha(study.alphas[-1])}, {_names(cheaper)} "
        f"{'holds' if len(cheaper) == 1 else 'hold'} a cheaper orbit than at "
        f"{_alpha(study.alphas[0])}"
        + (f", lower and worse than the best fixed threshold's ({_names(worse)})" if worse else "")
        + "."
    )


def _names(keys: Iterable[Key]) -> str:
    keys, words = list(keys), []
    for key in keys:
        label = features_label(key)
        if len({k[4] for k in keys}) > 1:
            label += f" {UNDER[key[4]]}"
        words.append(label)
    return _and(words)


def _word(outcome: str, other: str) -> str:
    return {
        "better": f"beats {other}",
        "worse": f"loses to {other}",
        "tie": f"ties {other}",
    }.get(outcome, f"is mixed against {other} ({outcome})")


def _and(items: Iterable[Any]) -> str:
    words = [str(i) for i in items]
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " and " + words[-1]
