"""Each learner's few hyperparameters, as a grid sets them (`[settings.LEARNER]`) and as
`gyre tune` searches them. The defaults are the learners' own, untuned; a grid that sets none
runs every learner as it did before these existed (and its cached cells stay valid).
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from app.learning.fitted_q import FittedQSettings
from app.learning.model_free import Decay


class _Settings(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class TabularSettings(_Settings):
    """Differential Q-learning's step size β and exploration ε, each start / (1 + t / half_life)
    floored at 0.01, and η, the share of β by which R̄ moves."""

    step_size: float = Field(0.5, gt=0, le=1)
    epsilon: float = Field(0.2, ge=0, le=1)
    half_life: float = Field(20_000, gt=0)
    average_step: float = Field(0.1, gt=0, le=1)

    def learner_kwargs(self) -> dict[str, Any]:
        return {
            "step_size": Decay(self.step_size, self.half_life, floor=0.01),
            "epsilon": Decay(self.epsilon, self.half_life, floor=0.01),
            "average_step": self.average_step,
        }


class TileSettings(TabularSettings):
    """The tabular learner's, and the tile coder's tiles per dimension and tilings."""

    tiles_per_dim: int = Field(8, ge=1, le=64)
    n_tilings: int = Field(8, ge=1, le=64)


class PPOSettings(_Settings):
    """Stable-Baselines3's PPO: the step size of its optimiser, its discount γ (the average
    reward has none: γ sets how far ahead it looks), the entropy bonus and epochs per rollout."""

    learning_rate: float = Field(3e-4, gt=0, le=0.1)
    gamma: float = Field(0.99, gt=0, lt=1)
    ent_coef: float = Field(0.0, ge=0, le=1)
    n_epochs: int = Field(10, ge=1, le=100)


class FittedQGridSettings(_Settings):
    """Fitted Q iteration's backups, ensemble size and smallest leaf (app.learning.fitted_q)."""

    iterations: int = Field(FittedQSettings.iterations, ge=1, le=1000)
    trees: int = Field(FittedQSettings.trees, ge=1, le=1000)
    min_leaf: int = Field(FittedQSettings.min_leaf, ge=1, le=10_000)

    def fitted_q_settings(self) -> FittedQSettings:
        return FittedQSettings(self.iterations, self.trees, self.min_leaf)


class ModelBasedSettings(_Settings):
    """The paper's learner has no settings beyond the grid's axes (N_s is one of them)."""


SETTINGS: dict[str, type[_Settings]] = {
    "model_based": ModelBasedSettings,
    "fitted_q": FittedQGridSettings,
    "q_learning": TabularSettings,
    "tile_q": TileSettings,
    "ppo": PPOSettings,
}


class LearnerSettings(_Settings):
    """The grid's `[settings]` table: any learner's, each validated by its own model."""

    model_based: ModelBasedSettings = ModelBasedSettings()
    fitted_q: FittedQGridSettings = FittedQGridSettings()
    q_learning: TabularSettings = TabularSettings()
    tile_q: TileSettings = TileSettings()
    ppo: PPOSettings = PPOSettings()

    def given(self, learner: str) -> tuple[tuple[str, Any], ...]:
        """The settings of `learner` the grid sets away from its defaults, sorted: the part of
        a cell's identity (its cache key) they are."""
        return tuple(sorted(getattr(self, learner).model_dump(exclude_defaults=True).items()))


# Every learner with its own defaults: what a grid without `[settings]` runs.
UNTUNED = LearnerSettings()
