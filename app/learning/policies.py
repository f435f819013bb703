"""Decision rules mapping the last revolution's features to the next action."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from app.learning.transitions import A0, A1


class Policy(Protocol):
    def decide(self, features: np.ndarray) -> int:
        """The action index for the next revolution given the last one's features (d,)."""
        ...


@dataclass(frozen=True)
class ThresholdPolicy:
    """The paper's rule: a1 while H̄ < θ (px), else a0. θ = +∞ is always a1, θ = −∞ always a0."""

    theta: float

    def __post_init__(self) -> None:
        if math.isnan(self.theta):
            raise ValueError("theta must be a number or ±inf, got NaN")

    def decide(self, features: np.ndarray) -> int:
        return A1 if float(np.asarray(features, dtype=float).reshape(-1)[0]) < self.theta else A0


@dataclass(frozen=True, eq=False)
class TablePolicy:
    """The action of the grounded state whose centre (S, k) is nearest to the first k features."""

    centers: np.ndarray
    actions: np.ndarray

    def __post_init__(self) -> None:
        centers = np.asarray(self.centers, dtype=float)
        actions = np.asarray(self.actions, dtype=int)
        if centers.ndim != 2 or centers.shape[0] == 0 or actions.shape != (centers.shape[0],):
            raise ValueError(
                f"need centers (S, k) and actions (S,), got {centers.shape} and {actions.shape}"
            )
        if np.any(actions < 0):
            raise ValueError("actions must be action indices >= 0")
        object.__setattr__(self, "centers", centers)
        object.__setattr__(self, "actions", actions)

    def decide(self, features: np.ndarray) -> int:
        point = np.asarray(features, dtype=float).reshape(-1)[: self.centers.shape[1]]
        if point.size != self.centers.shape[1]:
            raise ValueError(f"need at least {self.centers.shape[1]} features, got {point.size}")
        distances = np.sum((self.centers - point) ** 2, axis=1)
        return int(self.actions[np.argmin(distances)])


@dataclass(frozen=True)
class ConstantPolicy:
    """The same action every revolution (e.g. a1 only, or a0 only)."""

    action: int

    def __post_init__(self) -> None:
        if self.action < 0:
            raise ValueError(f"action must be an action index >= 0, got {self.action}")

    def decide(self, features: np.ndarray) -> int:
        return self.action
