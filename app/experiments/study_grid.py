"""A study's grid (TOML): sweeps over learner configurations, each run on every α and seed.

Two kinds of grid. Without `snapshots`, each cell explores `budget` runs (each as long as one run
of the probing schedule) by its `exploration` scheme, fits and is evaluated. With `snapshots`
(revolutions of experience), each configuration learns once per seed up to `budget` revolutions
and is evaluated at every snapshot on the way: the learning curve of the sample-efficiency
experiment, where model-free learners take part.
"""

from __future__ import annotations

import itertools
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from app.experiments.learner_settings import LearnerSettings
from app.learning.grounding import GroundingMethod
from app.vision.features import FEATURE_GROUPS, feature_columns

Axis = Literal["features", "grounding", "n_states", "budget", "learner", "exploration"]
AXES: tuple[Axis, ...] = ("features", "grounding", "n_states", "budget", "learner", "exploration")
# Batch learners learn from the data their exploration gathered: model_based, the paper's (ground,
# count, solve), and fitted_q (app.learning.fitted_q, model-free). On-line learners explore by
# their own ε-greedy rule: app.learning.model_free's, and PPO of Stable-Baselines3 (gyre[rl]).
Learner = Literal["model_based", "fitted_q", "q_learning", "tile_q", "ppo"]
BATCH: tuple[Learner, ...] = ("model_based", "fitted_q")
ON_LINE: tuple[Learner, ...] = ("q_learning", "tile_q", "ppo")
# How a batch learner's data is gathered (app.experiments.exploration): the paper's probing
# schedule, random actions, optimism for rarely tried state–action pairs, or, in a snapshot grid,
# the ε-greedy experience of the tabular Q-learner of the cell's states (the on-line learner's own
# data, at the cell's α). An on-line learner takes the default alone.
Exploration = Literal["probing", "random", "optimistic", "epsilon_greedy"]
EXPLORATIONS: tuple[Exploration, ...] = ("probing", "random", "optimistic", "epsilon_greedy")
MAX_PROBING_RUNS = 64
MAX_EXPERIENCE = 100_000


class GridError(ValueError):
    """A grid file that cannot be read or is invalid; the message names the key."""


@dataclass(frozen=True, order=True)
class Config:
    """One learner: state features, grounding, N_s, exploration budget (runs of a probing run's
    length, or the most revolutions of experience in a snapshot grid), the learning method and
    the exploration scheme. Its repr names the cell's cached tasks (study.LearnerTask.key)."""

    features: tuple[str, ...]
    grounding: GroundingMethod
    n_states: int
    budget: int
    learner: Learner = "model_based"
    exploration: Exploration = "probing"

    @property
    def label(self) -> str:
        return (
            f"{self.learner} {'+'.join(self.features)} {self.grounding} N_s={self.n_states} "
            f"b={self.budget} {self.exploration}"
        )


class Sweep(BaseModel):
    """Axes given as lists are crossed; the rest come from the grid's defaults."""

    model_config = ConfigDict(extra="forbid")
    name: str
    features: list[list[str]] | None = None
    grounding: list[GroundingMethod] | None = None
    n_states: list[int] | None = None
    budget: list[int] | None = None
    learner: list[Learner] | None = None
    exploration: list[Exploration] | None = None

    @field_validator("features")
    @classmethod
    def _known(cls, features: list[list[str]] | None) -> list[list[str]] | None:
        for names in features or ():
            feature_columns(names)
        return features


class Grid(BaseModel):
    """The grid file: defaults of each axis, the sweeps, α values, seeds and evaluation sizes.

    budget is counted in runs as long as one of the paper's probing schedule a1^k a0^k a1^k a0^10,
    k = 1…k_max (265 revolutions each for k_max = 10; 2 runs are the paper's ≈ 530 transitions),
    whatever the exploration scheme plays in them, or, in a grid with `snapshots`, in revolutions
    of experience (the most a configuration learns from).
    """

    model_config = ConfigDict(extra="forbid")
    features: list[str] = ["h_bar"]
    grounding: GroundingMethod = "kmeans"
    n_states: int = Field(10, ge=1, le=200)
    budget: int = Field(2, ge=1, le=MAX_EXPERIENCE)
    learner: Learner = "model_based"
    exploration: Exploration = "probing"
    alphas: list[float] = Field([1.0, 2.0], min_length=1)
    seeds: int = Field(10, ge=1, le=1000)
    k_max: int = Field(10, ge=1, le=20)
    revolutions: int = Field(1000, ge=1, le=100_000)
    fit_seeds: int = Field(5, ge=1, le=20)
    # The fixed thresholds θ (px) the learners are compared with, plus θ = ∞ (a1 always).
    oracle_thresholds: list[float] = Field(
        default_factory=lambda: [25.0, 26.0, 26.5, 27.0, 27.5, 28.0], min_length=1
    )
    # Revolutions of experience at which each learner is evaluated (a learning-curve grid).
    snapshots: list[int] | None = Field(None, min_length=1)
    # Each learner's hyperparameters ([settings.q_learning] …), its own defaults where unset.
    settings: LearnerSettings = LearnerSettings()
    sweeps: list[Sweep] = Field(min_length=1)

    @field_validator("features")
    @classmethod
    def _known(cls, features: list[str]) -> list[str]:
        feature_columns(features)
        return features

    @field_validator("snapshots")
    @classmethod
    def _experience(cls, snapshots: list[int] | None) -> list[int] | None:
        if snapshots is not None and not all(1 <= s <= MAX_EXPERIENCE for s in snapshots):
            raise ValueError(f"snapshots must lie within 1..{MAX_EXPERIENCE} revolutions")
        return None if snapshots is None else sorted(set(snapshots))

    @model_validator(mode="after")
    def _budgets(self) -> Grid:
        for config in self.configs():
            if self.snapshots is None and config.learner != "model_based":
                raise ValueError(f"learner {config.learner!r} needs a grid with snapshots")
            if self.snapshots is None and config.exploration == "epsilon_greedy":
                raise ValueError("exploration 'epsilon_greedy' needs a grid with snapshots")
            if config.learner in ON_LINE and config.exploration != "probing":
                raise ValueError(
                    f"exploration {config.exploration!r} is for the batch learners {BATCH}; "
                    f"{config.learner!r} explores on-line (put it in a sweep of its own)"
                )
            if self.snapshots is None and config.budget > MAX_PROBING_RUNS:
                raise ValueError(f"budget must be at most {MAX_PROBING_RUNS} probing runs")
            if self.snapshots is not None and config.budget < self.snapshots[0]:
                raise ValueError(
                    f"budget {config.budget} is fewer revolutions than the first of snapshots"
                )
        return self

    def configs(self) -> list[Config]:
        """Every distinct configuration of every sweep, in a stable order."""
        found: dict[Config, None] = {}
        for sweep in self.sweeps:
            axes = [getattr(sweep, axis) or [self._default(axis)] for axis in AXES]
            for features, grounding, n_states, budget, learner, exploration in itertools.product(
                *axes
            ):
                names = tuple(n for n in FEATURE_GROUPS if n in feature_columns_of(features))
                found[Config(names, grounding, n_states, budget, learner, exploration)] = None
        return list(found)

    def settings_key(self, config: Config) -> tuple[tuple[str, Any], ...]:
        """The settings a configuration's cells depend on that the grid sets (none: ()): its
        learner's, and for ε-greedy experience the tabular Q-learner's whose it is."""
        given = self.settings.given(config.learner)
        if config.exploration == "epsilon_greedy" and (
            explorer := self.settings.given("q_learning")
        ):
            given += (("q_learning", explorer),)
        return given

    def snapshots_of(self, config: Config) -> list[int]:
        """The revolutions of experience at which a configuration is evaluated (its budget last)."""
        return sorted({s for s in self.snapshots or () if s <= config.budget} | {config.budget})

    def _default(self, axis: Axis) -> Any:
        return self.features if axis == "features" else getattr(self, axis)

    @property
    def thresholds(self) -> list[float]:
        return [*sorted(set(self.oracle_thresholds)), math.inf]


def feature_columns_of(features: list[str]) -> set[str]:
    """The feature names (groups) a list selects, H̄ always among them."""
    columns = feature_columns(features)
    return {name for name, cols in FEATURE_GROUPS.items() if set(cols) <= set(columns)}


def load_grid(path: Path, quick: bool = False) -> Grid:
    """Read and validate a grid file; `quick` shrinks it to a smoke run (see QUICK)."""
    try:
        data = tomllib.loads(path.read_text())
        grid = Grid.model_validate(data)
    except OSError as error:
        raise GridError(f"{path}: {error}") from None
    except tomllib.TOMLDecodeError as error:
        raise GridError(f"{path}: {error}") from None
    except (ValidationError, ValueError) as error:
        raise GridError(f"{path}: {error}") from None
    return quick_grid(grid) if quick else grid


def quick_grid(grid: Grid) -> Grid:
    """The grid's sweeps on a smoke-test scale: 2 seeds, short probing, 60-revolution
    evaluations, one fit seed, three oracle thresholds, N_s and budgets capped (a snapshot
    grid keeps its first two snapshots, and learns up to the second)."""
    snapshots = None if grid.snapshots is None else grid.snapshots[:2]
    cap = 2 if snapshots is None else snapshots[-1]
    sweeps = [
        s.model_copy(
            update={
                "n_states": None if s.n_states is None else sorted({min(n, 6) for n in s.n_states}),
                "budget": None if s.budget is None else sorted({min(b, cap) for b in s.budget}),
            }
        )
        for s in grid.sweeps
    ]
    thresholds = sorted(grid.oracle_thresholds)
    return grid.model_copy(
        update={
            "seeds": 2,
            "k_max": 5,
            "revolutions": 60,
            "fit_seeds": 1,
            "n_states": min(grid.n_states, 6),
            "budget": min(grid.budget, cap),
            "snapshots": snapshots,
            "oracle_thresholds": [thresholds[0], thresholds[len(thresholds) // 2], thresholds[-1]],
            "sweeps": sweeps,
        }
    )
