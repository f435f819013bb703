"""Fitted Q iteration: a model-free learner of a fixed batch of transitions, to learn from exactly
the data the paper's model-based learner is given.

Ernst, Geurts & Wehenkel (2005), "Tree-based batch mode reinforcement learning": each iteration
regresses Q_{k+1}(s, a) on r + maxₐ′ Q_k(s′, a′) with extremely randomized trees, one ensemble
per action. The paper's criterion is the long-run average reward, not a discounted one, so this
is the relative form of value iteration: the targets have the data's mean maxₐ′ Q_k(s′, a′)
taken off, which keeps them bounded and leaves the greedy policy as it is. It needs no grounding
of states: the trees read the continuous features, H̄ and any richer ones, as they are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from sklearn.ensemble import ExtraTreesRegressor

from app.learning.errors import FitInputError
from app.learning.transitions import N_ACTIONS, TransitionSet


@dataclass(frozen=True)
class FittedQSettings:
    """iterations: Bellman backups (the horizon the values look ahead, in revolutions);
    trees and min_leaf: each ensemble's size and its smallest leaf (the smoothing)."""

    iterations: int = 50
    trees: int = 30
    min_leaf: int = 5

    def __post_init__(self) -> None:
        if self.iterations < 1 or self.trees < 1 or self.min_leaf < 1:
            raise ValueError(f"iterations, trees and min_leaf must be at least 1, got {self}")


@dataclass(frozen=True, eq=False)
class FittedQPolicy:
    """The greedy action of the last iteration's ensembles; an action never tried in the data
    is never chosen."""

    ensembles: tuple[ExtraTreesRegressor | None, ...]
    features: tuple[str, ...]

    def values(self, rows: np.ndarray) -> np.ndarray:
        """(n, A) Q of each row of features (n, d); −∞ for an action without data."""
        rows = np.asarray(rows, dtype=float).reshape(-1, len(self.features))
        return np.column_stack(
            [
                np.full(len(rows), -np.inf) if ensemble is None else ensemble.predict(rows)
                for ensemble in self.ensembles
            ]
        )

    def decide(self, features: np.ndarray) -> int:
        return int(np.argmax(self.values(features)[0]))


def fitted_q(
    transitions: TransitionSet,
    alpha: float,
    features: tuple[str, ...],
    settings: FittedQSettings = FittedQSettings(),
    random_state: int = 0,
) -> FittedQPolicy:
    """The greedy policy of fitted Q iteration on the usable transitions, with the model-based
    learner's reward H̄′ − α·C per revolution (C as recorded)."""
    if len(features) != transitions.n_features:
        raise FitInputError(
            "features", f"features {features} must name the {transitions.n_features} columns"
        )
    usable = transitions.usable_to_fit()
    start = transitions.start[usable]
    successor = transitions.features[usable]
    action = transitions.action[usable]
    reward = successor[:, 0] - alpha * transitions.cost[usable]
    n_actions = max(N_ACTIONS, int(action.max()) + 1)
    tried = [a for a in range(n_actions) if np.any(action == a)]
    policy = FittedQPolicy((None,) * n_actions, features)
    for iteration in range(settings.iterations):
        following = np.zeros(len(start)) if iteration == 0 else policy.values(successor).max(axis=1)
        target = reward + following - following.mean()
        ensembles: list[ExtraTreesRegressor | None] = [None] * len(policy.ensembles)
        for a in tried:
            rows = action == a
            ensemble = ExtraTreesRegressor(
                n_estimators=settings.trees,
                min_samples_leaf=settings.min_leaf,
                random_state=random_state + a,
                n_jobs=1,
            )
            ensembles[a] = ensemble.fit(start[rows], target[rows])
        policy = FittedQPolicy(tuple(ensembles), features)
    return policy
