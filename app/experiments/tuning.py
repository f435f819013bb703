"""`gyre tune`: a learner's few hyperparameters searched by Optuna (TPE) on seeds kept apart from
the ones a study reports, so no reported number is a tuned one.

A trial runs the learner's configuration of a snapshot grid with the trial's settings, on each
tuning seed, up to a tuning budget; its score is the mean R̄ over those seeds and the grid's
snapshots up to that budget, so a learner is rewarded for learning early as well as well. The
trials live in an Optuna SQLite file beside the result, so a killed search resumes where it
stopped; the result (`LEARNER.json`) keeps every trial with its settings, score and CPU time,
and the learner's defaults scored the same way, so a reader sees what the tuning bought; where
no trial beats the defaults, they are the best.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import joblib
import numpy as np
import optuna

from app.experiments.learner_settings import UNTUNED, LearnerSettings
from app.experiments.study_curves import CurveTask, curve_rows
from app.experiments.study_grid import BATCH, Config, Grid
from app.progress import SILENT, Progress

TUNING_SEEDS = (900, 901)
SAMPLER_SEED = 0
# A space gives a trial's settings of its learner. The states are not tuned: every grounded
# learner (model-based, tabular Q) keeps the grid's N_s, the paper's 10, so that they compare on
# the same states (docs/study.md sweeps N_s for the model-based learner), and the model-based
# learner has nothing else to tune.
Space = Callable[[optuna.Trial], dict[str, Any]]


def _tabular(trial: optuna.Trial) -> dict[str, Any]:
    return {
        "step_size": trial.suggest_float("step_size", 0.02, 1.0, log=True),
        "epsilon": trial.suggest_float("epsilon", 0.01, 0.5, log=True),
        "half_life": trial.suggest_float("half_life", 1e3, 1e5, log=True),
        "average_step": trial.suggest_float("average_step", 0.01, 1.0, log=True),
    }


SPACES: dict[str, Space] = {
    "fitted_q": lambda t: {
        "iterations": t.suggest_categorical("iterations", [10, 25, 50, 100]),
        "min_leaf": t.suggest_int("min_leaf", 1, 50, log=True),
    },
    "q_learning": _tabular,
    "tile_q": lambda t: (
        _tabular(t)
        | {
            "tiles_per_dim": t.suggest_categorical("tiles_per_dim", [4, 8, 16]),
            "n_tilings": t.suggest_categorical("n_tilings", [4, 8, 16]),
        }
    ),
    "ppo": lambda t: {
        "learning_rate": t.suggest_float("learning_rate", 1e-5, 3e-3, log=True),
        "gamma": t.suggest_float("gamma", 0.9, 0.999),
        "ent_coef": t.suggest_float("ent_coef", 1e-5, 0.05, log=True),
        "n_epochs": t.suggest_categorical("n_epochs", [3, 5, 10, 20]),
    },
}


class TuningError(ValueError):
    """A search that cannot be run as asked; `field` names the option it is about."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


@dataclass(frozen=True)
class Search:
    """What is tuned: a configuration of the grid, on `seeds` at α, up to `budget` revolutions."""

    grid: Grid
    config: Config
    seeds: tuple[int, ...]
    alpha: float
    budget: int

    @property
    def snapshots(self) -> list[int]:
        return [s for s in self.grid.snapshots if s <= self.budget]


def search_of(
    grid: Grid,
    learner: str,
    features: Sequence[str] | None = None,
    seeds: Sequence[int] = TUNING_SEEDS,
    alpha: float = 1.0,
    budget: int = 10_000,
) -> Search:
    """The grid's first configuration of `learner` (with these features, if given), checked."""
    if learner not in SPACES:
        raise TuningError("learner", f"{learner} has no settings to tune; tuned: {list(SPACES)}")
    if grid.snapshots is None:
        raise TuningError("grid", "tuning needs a grid with snapshots (a learning curve)")
    configs = [
        c
        for c in grid.configs()
        if c.learner == learner and (features is None or c.features == tuple(features))
    ]
    if not configs:
        raise TuningError("learner", f"the grid has no configuration of {learner} {features}")
    reported = [s for s in seeds if s < grid.seeds]
    if reported:
        raise TuningError(
            "seeds", f"seeds {reported} are among the grid's reported 0..{grid.seeds - 1}"
        )
    if budget < grid.snapshots[0]:
        raise TuningError("budget", f"budget {budget} is before the grid's first snapshot")
    config = replace(configs[0], budget=min(configs[0].budget, budget))
    return Search(grid.model_copy(update={"alphas": [alpha]}), config, tuple(seeds), alpha, budget)


def trial_rows(search: Search, settings: dict[str, Any], jobs: int) -> list[dict[str, Any]]:
    """Every row of one trial: the configuration with these settings on each tuning seed."""
    learner = search.config.learner
    tuned = LearnerSettings.model_validate(search.grid.settings.model_dump() | {learner: settings})
    grid = search.grid.model_copy(update={"settings": tuned, "snapshots": search.snapshots})
    alpha = None if learner in BATCH else search.alpha
    tasks = [CurveTask(search.config, seed, alpha) for seed in search.seeds]
    parallel = joblib.Parallel(n_jobs=min(jobs, len(tasks)))
    return [
        row for rows in parallel(joblib.delayed(curve_rows)(t, grid) for t in tasks) for row in rows
    ]


def tune(
    search: Search, trials: int, out: Path, jobs: int = 2, progress: Progress = SILENT
) -> dict[str, Any]:
    """Run the trials not yet in OUT's storage, up to `trials`; write and return the result."""
    learner = search.config.learner
    out.mkdir(parents=True, exist_ok=True)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(
        study_name=f"{learner}-{'+'.join(search.config.features)}",
        storage=f"sqlite:///{out / f'{learner}.sqlite3'}",
        direction="maximize",
        sampler=optuna.samplers.TPESampler(seed=SAMPLER_SEED),
        load_if_exists=True,
    )
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    progress.start(f"tune {learner}", trials + 1)
    progress.advance(len(done) + ("untuned" in study.user_attrs))

    def objective(trial: optuna.Trial) -> float:
        settings = SPACES[learner](trial)
        rows = trial_rows(search, settings, jobs)
        trial.set_user_attr("cpu_seconds", _cpu_seconds(rows))
        trial.set_user_attr("settings", settings)
        progress.advance()
        return _score(rows)

    def write(study: optuna.Study, _trial: optuna.trial.FrozenTrial | None) -> None:
        """The result so far, after every trial: a search cut short still says what it found."""
        (out / f"{learner}.json").write_text(json.dumps(result_of(study, search), indent=2))

    if len(done) < trials:
        study.optimize(objective, n_trials=trials - len(done), callbacks=[write])
    if "untuned" not in study.user_attrs:
        rows = trial_rows(search, {}, jobs)
        study.set_user_attr("untuned", {"score": _score(rows), "cpu_seconds": _cpu_seconds(rows)})
        progress.advance()
    write(study, None)
    return result_of(study, search)


def _score(rows: list[dict[str, Any]]) -> float:
    return float(np.mean([r["r_bar"] for r in rows]))


def _cpu_seconds(rows: list[dict[str, Any]]) -> float:
    return float(sum(r["cpu_seconds"] for r in rows))


def result_of(study: optuna.Study, search: Search) -> dict[str, Any]:
    """The search, each complete trial, the CPU time they cost, the learner's default settings
    scored the same way (null until the trials are done), and the best: the best trial's
    settings, or the defaults where no trial scored higher (its `trial` null)."""
    learner = search.config.learner
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    top = max(complete, key=lambda t: t.value)
    best = {"settings": top.user_attrs["settings"], "score": top.value, "trial": top.number}
    untuned = study.user_attrs.get("untuned")
    defaults = getattr(UNTUNED, learner).model_dump()
    if untuned is not None and untuned["score"] >= top.value:
        best = {"settings": defaults, "score": untuned["score"], "trial": None}
    return {
        "learner": learner,
        "configuration": search.config.label,
        "seeds": list(search.seeds),
        "alpha": search.alpha,
        "budget": search.budget,
        "snapshots": search.snapshots,
        "evaluation_revolutions": search.grid.revolutions,
        "score": "mean R̄ over the seeds and snapshots (px/revolution)",
        "trials": [
            {
                "number": t.number,
                "settings": t.user_attrs["settings"],
                "score": t.value,
                "cpu_seconds": t.user_attrs["cpu_seconds"],
            }
            for t in complete
        ],
        "best": best,
        "cpu_seconds": float(sum(t.user_attrs["cpu_seconds"] for t in complete)),
        "untuned": None if untuned is None else {"settings": defaults} | untuned,
    }


def settings_toml(result: dict[str, Any]) -> str:
    """The best settings as the grid's `[settings.LEARNER]` table."""
    lines = [f"[settings.{result['learner']}]"]
    lines += [f"{k} = {_toml(v)}" for k, v in sorted(result["best"]["settings"].items())]
    return "\n".join(lines) + "\n"


def _toml(value: Any) -> str:
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"no TOML number for {value}")
    return f"{value:.6g}" if isinstance(value, float) else str(value)
