"""The cells of a snapshot grid: each learner learns once per seed and is evaluated at every
snapshot of its experience, so one run gives the whole learning curve.

- A batch learner (the model-based one, or fitted Q iteration) gathers data by its scheme up to
  its budget and learns from the first `experience` revolutions, for every α. The schemes of
  app.experiments.exploration run each run on a fresh rig from rest; `epsilon_greedy` takes the
  tabular Q-learner's experience at the cell's α, so its cells are one per α.
- An on-line learner learns as it goes, one run per α (its reward depends on α), and its greedy
  policy is frozen at each snapshot (app.experiments.model_free_runs).

Every policy is evaluated like the study's other cells: `grid.revolutions` from rest on the
seed's evaluation rig (common random numbers with the best fixed threshold).
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.experiments.dataset import transitions_from_revolutions
from app.experiments.exploration import exploration_runs
from app.experiments.model_free_runs import epsilon_greedy_trajectory, learn_with_snapshots
from app.experiments.runs import EVALUATION_RUN, evaluate, run_seed
from app.experiments.study_grid import ON_LINE, Config, Grid
from app.learning import ThresholdPolicy, fit_model
from app.learning.fit import FittedModel
from app.learning.fitted_q import fitted_q
from app.learning.policies import Policy, TablePolicy
from app.learning.transitions import TransitionSet
from app.vision.features import feature_columns


@dataclass(frozen=True)
class CurveTask:
    """One configuration on one seed, learning up to its budget; alpha None: every α at once.
    settings: the hyperparameters the grid sets for it (Grid.settings_key), part of its key."""

    config: Config
    seed: int
    alpha: float | None
    settings: tuple[tuple[str, Any], ...] = ()

    @property
    def key(self) -> str:
        identity = repr(self.config) + (repr(self.settings) if self.settings else "")
        digest = hashlib.sha1(identity.encode()).hexdigest()[:12]
        alpha = "all" if self.alpha is None else f"{self.alpha:g}"
        return f"curve-s{self.seed}-a{alpha}-{digest}"


def curve_tasks(grid: Grid, seeds: Sequence[int]) -> list[CurveTask]:
    """A task per configuration and seed; one per α too where the experience depends on α."""
    tasks = []
    for config in grid.configs():
        per_alpha = config.learner in ON_LINE or config.exploration == "epsilon_greedy"
        alphas = grid.alphas if per_alpha else [None]
        settings = grid.settings_key(config)
        tasks += [CurveTask(config, seed, alpha, settings) for seed in seeds for alpha in alphas]
    return tasks


def curve_rows(task: CurveTask, grid: Grid) -> list[dict[str, Any]]:
    """One row per snapshot and α: R̄, H̄, C̄ of the policy learnt from that much experience."""
    clock = TaskClock()
    config = task.config
    columns = feature_columns(config.features)
    snapshots = grid.snapshots_of(config)
    if config.learner not in ON_LINE:
        rows = _batch(task, columns, snapshots, grid)
    else:
        learnt = learn_with_snapshots(
            config.learner,
            columns,
            config.grounding,
            config.n_states,
            task.alpha,
            task.seed,
            snapshots,
            grid.k_max,
            grid.settings,
        )
        evaluated: list = []
        rows = []
        for experience, policy in learnt:
            summary = evaluation_of(policy, evaluated, grid, task.seed).summary(task.alpha)
            rows.append(_row(config, task.seed, task.alpha, experience, summary, math.nan, policy))
    return clock.share(rows)


def _batch(
    task: CurveTask, columns: tuple[str, ...], snapshots: Sequence[int], grid: Grid
) -> list[dict[str, Any]]:
    """The scheme's data up to the budget, learnt from at each snapshot's first revolutions (for
    the task's α, or every α)."""
    config, seed = task.config, task.seed
    alphas = grid.alphas if task.alpha is None else [task.alpha]
    experience_of = _experience(task, columns, grid)
    rows, evaluated = [], []
    for experience in snapshots:
        transitions = experience_of(experience)
        for alpha in alphas:
            if config.learner == "fitted_q":
                settings = grid.settings.fitted_q.fitted_q_settings()
                policy, r_hat = fitted_q(transitions, alpha, columns, settings, seed), math.nan
            else:
                model = fit_cell(transitions, alpha, config, grid)
                policy, r_hat = model.policy(), model.policy_r_hat
            summary = evaluation_of(policy, evaluated, grid, seed).summary(alpha)
            rows.append(_row(config, seed, alpha, experience, summary, r_hat, policy))
    return rows


def _experience(
    task: CurveTask, columns: tuple[str, ...], grid: Grid
) -> Callable[[int], TransitionSet]:
    """The transitions of the first so many revolutions of the cell's data, up to its budget."""
    config = task.config
    if config.exploration == "epsilon_greedy":
        trajectory = epsilon_greedy_trajectory(
            columns,
            config.grounding,
            config.n_states,
            task.alpha,
            task.seed,
            config.budget,
            grid.k_max,
            grid.settings,
        )
        return trajectory.transitions
    runs = exploration_runs(config, task.seed, grid.k_max)
    recorded: list[list] = []
    while sum(map(len, recorded)) < config.budget:
        recorded.append(next(runs))
    return lambda experience: transitions_from_revolutions(_first(recorded, experience), columns)


def _first(runs: Sequence[list], revolutions: int) -> list[list]:
    """The runs' first `revolutions` revolutions, in order (the last run cut short)."""
    kept, left = [], revolutions
    for run in runs:
        if left <= 0:
            break
        kept.append(run[:left])
        left -= len(run)
    return kept


def _row(config: Config, seed: int, alpha: float, experience: int, summary, r_hat, policy):
    threshold = isinstance(policy, ThresholdPolicy)
    return {
        "learner": config.learner,
        "features": "+".join(config.features),
        "grounding": config.grounding,
        "n_states": config.n_states,
        "exploration": config.exploration,
        "budget": experience,
        "alpha": alpha,
        "seed": seed,
        "transitions": experience,
        "is_threshold": threshold,
        "theta": policy.theta if threshold else math.nan,
        "h_bar": summary.h_bar,
        "c_bar": summary.c_bar,
        "r_bar": summary.r_bar,
        "r_hat": r_hat,
    }


class TaskClock:
    """A task's wall and CPU time (its process's, time.process_time), shared out over its rows:
    summed over a study's rows they give what the study cost."""

    def __init__(self) -> None:
        self.wall, self.cpu = time.perf_counter(), time.process_time()

    def share(self, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
        wall = (time.perf_counter() - self.wall) / len(rows)
        cpu = (time.process_time() - self.cpu) / len(rows)
        return [row | {"seconds": wall, "cpu_seconds": cpu} for row in rows]


def _alike(one: Policy, other: Policy) -> bool:
    if isinstance(one, ThresholdPolicy) and isinstance(other, ThresholdPolicy):
        return one == other
    if not (isinstance(one, TablePolicy) and isinstance(other, TablePolicy)):
        return False
    a, b = one.grounding, other.grounding
    return (
        one.features == other.features
        and np.array_equal(one.actions, other.actions)
        and (a.method, a.exact_column) == (b.method, b.exact_column)
        and all(
            (x is None and y is None) or (x is not None and y is not None and np.array_equal(x, y))
            for x, y in ((a.centers, b.centers), (a.mean, b.mean), (a.scale, b.scale))
        )
    )


def fit_cell(transitions: TransitionSet, alpha: float, config: Config, grid: Grid) -> FittedModel:
    """The configuration's model of the transitions at α, fitted with the grid's seeds."""
    return fit_model(
        transitions,
        alpha,
        config.n_states,
        config.grounding,
        tuple(range(grid.fit_seeds)),
        features=feature_columns(config.features),
    )


def evaluation_of(policy: Policy, evaluated: list, grid: Grid, seed: int):
    """The evaluation of `policy`, reusing that of a policy that decides alike (an equal
    threshold, or a table of the same states and actions: at α = 1 and 2 a model often gives
    one); other policies are evaluated each time. Evaluations are deterministic for a seed."""
    for done, evaluation in evaluated:
        if _alike(done, policy):
            return evaluation
    evaluation = evaluate(policy, grid.revolutions, run_seed(seed, EVALUATION_RUN))
    evaluated.append((policy, evaluation))
    return evaluation
