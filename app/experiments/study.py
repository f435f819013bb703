"""`gyre study`: a grid of learners, each explored, fitted and evaluated on the simulated rig per
seed, and compared with the best fixed threshold at the same α and seed.

Tasks are independent and deterministic (each builds its own rigs from its seed), so they run
through joblib on local cores or, under a Dask client, on a cluster, with the same results. Every
finished task is written to DIR at once, so a killed study resumes where it stopped.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import joblib

from app.control.schedules import probing_run_length
from app.experiments.dataset import transitions_from_revolutions
from app.experiments.exploration import exploration_runs, exploration_summary
from app.experiments.runs import EVALUATION_RUN, evaluate, run_seed
from app.experiments.study_curves import (
    CurveTask,
    TaskClock,
    curve_rows,
    curve_tasks,
    evaluation_of,
    fit_cell,
)
from app.experiments.study_grid import Config, Grid
from app.learning import ThresholdPolicy
from app.progress import SILENT, Progress
from app.vision.features import FEATURE_NAMES, feature_columns


@dataclass(frozen=True)
class OracleTask:
    """One fixed threshold evaluated on one seed's rig (its H̄ and C̄ do not depend on α)."""

    seed: int
    theta: float

    @property
    def key(self) -> str:
        return f"oracle-s{self.seed}-t{self.theta:g}"


@dataclass(frozen=True)
class LearnerTask:
    """One configuration on one seed: explore, then fit and evaluate it for every α.

    Its key hashes the configuration's repr, exploration scheme included: the cells of grids
    from before the exploration axis (whose rows lack its columns) are not reused.
    """

    config: Config
    seed: int

    @property
    def key(self) -> str:
        digest = hashlib.sha1(repr(self.config).encode()).hexdigest()[:12]
        return f"cell-s{self.seed}-{digest}"


Task = OracleTask | LearnerTask | CurveTask


def oracle_rows(task: OracleTask, grid: Grid) -> list[dict[str, Any]]:
    """H̄ and C̄ of the threshold over `grid.revolutions` revolutions from rest."""
    clock = TaskClock()
    evaluation = evaluate(
        ThresholdPolicy(task.theta), grid.revolutions, run_seed(task.seed, EVALUATION_RUN)
    )
    summary = evaluation.summary(0.0)
    row = {"seed": task.seed, "theta": task.theta, "h_bar": summary.h_bar, "c_bar": summary.c_bar}
    return clock.share([row])


def learner_rows(task: LearnerTask, grid: Grid) -> list[dict[str, Any]]:
    """Explore `budget` runs by the cell's scheme, then per α fit, evaluate and predict R̂.

    Evaluations run on the seed's evaluation rig (common random numbers), so equal policies
    score equally and are run once.
    """
    clock = TaskClock()
    config = task.config
    runs = exploration_runs(config, task.seed, grid.k_max)
    recorded = list(itertools.islice(runs, config.budget))
    columns = feature_columns(config.features)
    transitions = transitions_from_revolutions(recorded, columns)
    explored = exploration_summary(transitions)
    rows = []
    evaluated: list = []
    for alpha in grid.alphas:
        model = fit_cell(transitions, alpha, config, grid)
        policy = model.policy()
        summary = evaluation_of(policy, evaluated, grid, task.seed).summary(alpha)
        rows.append(
            {
                "learner": config.learner,
                "features": "+".join(config.features),
                "grounding": config.grounding,
                "n_states": config.n_states,
                "exploration": config.exploration,
                "budget": config.budget,
                "alpha": alpha,
                "seed": task.seed,
                "transitions": model.n_transitions,
                "is_threshold": model.is_threshold,
                "theta": model.theta if model.is_threshold else math.nan,
                "h_bar": summary.h_bar,
                "c_bar": summary.c_bar,
                "r_bar": summary.r_bar,
                "r_hat": model.policy_r_hat,
                "available_pairs": int(model.seed_models[0].estimate.available.sum()),
            }
            | explored
        )
    return clock.share(rows)


def run_task(task: Task, grid: Grid) -> tuple[str, list[dict[str, Any]]]:
    if isinstance(task, OracleTask):
        return task.key, oracle_rows(task, grid)
    if isinstance(task, CurveTask):
        return task.key, curve_rows(task, grid)
    return task.key, learner_rows(task, grid)


def tasks_of(grid: Grid) -> list[Task]:
    """The oracle's evaluations first (each shared by every cell of its seed), then the cells:
    one per configuration and seed, or in a snapshot grid the learning curves."""
    oracle: list[Task] = [OracleTask(s, t) for s in range(grid.seeds) for t in grid.thresholds]
    if grid.snapshots is not None:
        return oracle + curve_tasks(grid, range(grid.seeds))
    cells: list[Task] = [LearnerTask(c, s) for c in grid.configs() for s in range(grid.seeds)]
    return oracle + cells


class StudyOutError(ValueError):
    """The output directory cannot hold this study (it holds another grid's)."""


class StudyStore:
    """Finished tasks as one JSON file each in DIR/tasks, written atomically; `for_grid` opens
    it to run a grid, the constructor only to read (a report of committed tasks)."""

    def __init__(self, out: Path) -> None:
        self.directory = out / "tasks"

    @classmethod
    def for_grid(cls, out: Path, grid: Grid) -> StudyStore:
        """The store of `out` for `grid`, made if new; StudyOutError if it holds another's."""
        store = cls(out)
        store.directory.mkdir(parents=True, exist_ok=True)
        manifest = out / "grid.json"
        document = grid.model_dump(mode="json")
        if manifest.exists() and json.loads(manifest.read_text()) != document:
            raise StudyOutError(
                f"{out} holds a study of another grid; use another --out or remove it"
            )
        manifest.write_text(json.dumps(document, indent=2))
        return store

    def done(self, task: Task) -> bool:
        return (self.directory / f"{task.key}.json").exists()

    def save(self, key: str, rows: list[dict[str, Any]]) -> None:
        path = self.directory / f"{key}.json"
        partial = path.with_suffix(".part")
        partial.write_text(json.dumps([_jsonable(row) for row in rows]))
        partial.replace(path)

    def rows(self, task: Task) -> list[dict[str, Any]]:
        rows = json.loads((self.directory / f"{task.key}.json").read_text())
        return [{k: _number(v) for k, v in row.items()} for row in rows]


def _number(value: Any) -> Any:
    """A stored value as it was: "inf" is ∞ and null is NaN (see _jsonable)."""
    return math.inf if value == "inf" else math.nan if value is None else value


def _jsonable(row: dict[str, Any]) -> dict[str, Any]:
    return {
        k: ("inf" if v == math.inf else None if isinstance(v, float) and math.isnan(v) else v)
        for k, v in row.items()
    }


@contextmanager
def cluster(scheduler: str | None) -> Iterator[None]:
    """joblib's Dask backend on the scheduler's cluster, or nothing (local loky processes)."""
    if scheduler is None:
        yield
        return
    from distributed import Client

    with Client(scheduler) as _client, joblib.parallel_config(backend="dask"):
        yield


def run_study(
    grid: Grid,
    out: Path,
    jobs: int = 2,
    scheduler: str | None = None,
    progress: Progress = SILENT,
    finished_only: bool = False,
) -> list[dict[str, Any]]:
    """Run the grid's unfinished tasks, keep each in `out`, and return every cell's row.

    Rows: one per configuration × α × seed, with R̄, H̄, C̄, R̂, |R̂ − R̄|/R̄, and the best fixed
    threshold's θ and R̄ at that α and seed, and the regret R̄_best − R̄ (negative where the
    learner beats every threshold). finished_only: run nothing, and return the rows of the
    configurations whose every seed is done (the report of a study stopped early).
    """
    store = StudyStore.for_grid(out, grid)
    tasks = tasks_of(grid)
    if finished_only:
        tasks = finished_tasks(tasks, store)
    todo = [task for task in tasks if not store.done(task)]
    progress.start("study cells", len(tasks))
    progress.advance(len(tasks) - len(todo))
    if todo:
        with cluster(scheduler):
            parallel = joblib.Parallel(n_jobs=jobs, return_as="generator_unordered")
            for key, rows in parallel(joblib.delayed(run_task)(task, grid) for task in todo):
                store.save(key, rows)
                progress.advance(stage=key)
    oracle = [row for t in tasks if isinstance(t, OracleTask) for row in store.rows(t)]
    cells = [row for t in tasks if not isinstance(t, OracleTask) for row in store.rows(t)]
    return compare_with_oracle(cells, oracle)


def oracle_of(grid: Grid, out: Path) -> list[dict[str, Any]]:
    """The fixed thresholds' H̄ and C̄ on each seed's evaluation rig that the cells in `out`
    were compared with (those finished)."""
    store = StudyStore(out)
    tasks = [t for t in tasks_of(grid) if isinstance(t, OracleTask) and store.done(t)]
    return [row for task in tasks for row in store.rows(task)]


def finished_tasks(tasks: Sequence[Task], store: StudyStore) -> list[Task]:
    """The done oracle tasks, and the cells of the configurations with every seed done."""
    unfinished = {t.config for t in tasks if not isinstance(t, OracleTask) and not store.done(t)}
    return [
        t
        for t in tasks
        if store.done(t) and (isinstance(t, OracleTask) or t.config not in unfinished)
    ]


def compare_with_oracle(
    cells: Sequence[dict[str, Any]], oracle: Sequence[dict[str, Any]]
) -> list[dict[str, Any]]:
    """Each cell with the best fixed threshold at its α and seed, its regret and |R̂ − R̄|/R̄."""
    by_seed: dict[int, list[dict[str, Any]]] = {}
    for row in oracle:
        by_seed.setdefault(row["seed"], []).append(row)
    compared = []
    for cell in cells:
        alpha = cell["alpha"]
        thresholds = by_seed[cell["seed"]]
        best = max(thresholds, key=lambda t: t["h_bar"] - alpha * t["c_bar"])
        best_r_bar = best["h_bar"] - alpha * best["c_bar"]
        compared.append(
            cell
            | {
                "r_hat_error": abs(cell["r_hat"] - cell["r_bar"]) / abs(cell["r_bar"]),
                "best_theta": best["theta"],
                "best_r_bar": best_r_bar,
                "regret": best_r_bar - cell["r_bar"],
            }
        )
    return compared


def settings_of(grid: Grid) -> dict[str, Any]:
    """The grid's fixed sizes, for the report."""
    fixed = asdict(
        Config(
            tuple(grid.features),
            grid.grounding,
            grid.n_states,
            grid.budget,
            grid.learner,
            grid.exploration,
        )
    )
    return fixed | {
        "snapshots": grid.snapshots,
        "alphas": grid.alphas,
        "seeds": grid.seeds,
        "revolutions": grid.revolutions,
        "k_max": grid.k_max,
        "fit_seeds": grid.fit_seeds,
        "oracle_thresholds": grid.thresholds,
        "recorded_features": list(FEATURE_NAMES),
        "cells": len(grid.configs()) * len(grid.alphas) * grid.seeds,
        "probing_run_revolutions": probing_run_length(1, grid.k_max),
    }
