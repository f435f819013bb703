"""Decision rules mapping the last revolution's features to the next action."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from app.learning.grounding import Grounding
from app.learning.transitions import A0, A1


class Policy(Protocol):
    """features: the names of the feature columns `decide` reads, in order (H̄ is "h_bar")."""

    @property
    def features(self) -> tuple[str, ...]: ...

    def decide(self, features: np.ndarray) -> int:
        """The action index for the next revolution given the last one's features (d,)."""
        ...


@dataclass(frozen=True)
class ThresholdPolicy:
    """The paper's rule: a1 while H̄ < θ (px), else a0. θ = +∞ is always a1, θ = −∞ always a0."""

    theta: float
    features: tuple[str, ...] = ("h_bar",)

    def __post_init__(self) -> None:
        if math.isnan(self.theta):
            raise ValueError("theta must be a number or ±inf, got NaN")

    def decide(self, features: np.ndarray) -> int:
        return A1 if float(np.asarray(features, dtype=float).reshape(-1)[0]) < self.theta else A0


@dataclass(frozen=True, eq=False)
class TablePolicy:
    """The nearest-centre table: the action of the grounded state nearest to the features.

    grounding: the states (its scaler, centres (S, k) and any exactly matched column);
    actions: (S,) the action of each state; features: the names of the k columns it reads.
    """

    grounding: Grounding
    actions: np.ndarray
    features: tuple[str, ...] = ("h_bar",)

    def __post_init__(self) -> None:
        actions = np.asarray(self.actions, dtype=int)
        if actions.shape != (self.grounding.n_states,):
            raise ValueError(
                f"need one action per state ({self.grounding.n_states}), got {actions.shape}"
            )
        if np.any(actions < 0):
            raise ValueError("actions must be action indices >= 0")
        if len(self.features) != self.grounding.centers.shape[1]:
            raise ValueError(
                f"{len(self.features)} feature names for centres of "
                f"{self.grounding.centers.shape[1]} columns"
            )
        object.__setattr__(self, "actions", actions)
        object.__setattr__(self, "features", tuple(self.features))

    @classmethod
    def of_states(
        cls, grounding: Grounding, policy: np.ndarray, features: tuple[str, ...]
    ) -> TablePolicy:
        """The table of a solved policy (S,), leaving out states without an action (−1)."""
        acting = np.asarray(policy) >= 0
        return cls(grounding.subset(acting), np.asarray(policy)[acting], features)

    def decide(self, features: np.ndarray) -> int:
        return int(self.decide_rows(np.asarray(features, dtype=float).reshape(1, -1))[0])

    def decide_rows(self, rows: np.ndarray) -> np.ndarray:
        """(n,) the action of each row of features (n, k): `decide` for many points at once."""
        return self.actions[self.grounding.assign(rows)]


@dataclass(frozen=True)
class ConstantPolicy:
    """The same action every revolution (e.g. a1 only, or a0 only)."""

    action: int
    features: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.action < 0:
            raise ValueError(f"action must be an action index >= 0, got {self.action}")

    def decide(self, features: np.ndarray) -> int:
        return self.action
