"""Fitting the paper's model: ground states, estimate and solve the MDP, average over seeds."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from app.learning.errors import FitInputError
from app.learning.estimation import MDPEstimate, estimate_mdp
from app.learning.grounding import Grounding, GroundingMethod, ground, is_exact
from app.learning.jsonable import array_from_json, from_json, to_json
from app.learning.policies import TablePolicy, ThresholdPolicy
from app.learning.solver import Solution, solve_average_reward
from app.learning.threshold import Threshold, extract_threshold
from app.learning.transitions import N_ACTIONS, TransitionSet, as_feature_rows
from app.progress import SILENT, Progress

# A policy over more than H̄ is a table, never a threshold on H̄ (its states differ in the rest).
NOT_A_THRESHOLD = Threshold(math.nan, False)
PAPER_SEEDS = (0, 1, 2, 3, 4)
# k-means restarts per seed in more than one dimension (in one, k-means is exact: see `ground`).
# With 1 or 3 restarts, a k-means seed of the reproduction (1 in 15 over its seeds 0–2) fell
# into a clustering where a rarely tried a1 is masked mid-orbit, and its policy was not a
# threshold.
PAPER_N_INIT = 10
# An action tried fewer times in a state is not offered there: one or two samples make a
# transition "probability" of 0 or 1 by chance, and the solver would exploit the luck (the
# paper is silent; 3 is also where the UI starts warning of low counts).
MIN_COUNT = 3
# Bounds of one fit, checked before any work: N_s ≤ 200 states (20× the paper's 10), at most 20
# seeds, and N_s × seeds ≤ 1000. A seed's stored model grows as N_s² (counts and P per action),
# so the product bound keeps the stored fit at most N_s · 1000 state² ≈ 200 000 entries per
# action (docs/api.md gives its measured size).
MAX_STATES = 200
MAX_SEEDS = 20
MAX_STATE_SEEDS = 1000


def check_fit_size(n_states: int, n_seeds: int) -> None:
    """Refuse a fit beyond MAX_STATES, MAX_SEEDS or MAX_STATE_SEEDS (FitInputError naming it)."""
    if not 1 <= n_states <= MAX_STATES:
        raise FitInputError("n_states", f"n_states must be within 1..{MAX_STATES}, got {n_states}")
    if not 1 <= n_seeds <= MAX_SEEDS:
        raise FitInputError("seeds", f"seeds: need 1..{MAX_SEEDS} seeds, got {n_seeds}")
    if n_states * n_seeds > MAX_STATE_SEEDS:
        raise FitInputError(
            "seeds",
            f"seeds: n_states × seeds = {n_states} × {n_seeds} = {n_states * n_seeds} is more "
            f"than the maximum of {MAX_STATE_SEEDS}",
        )


@dataclass(frozen=True, eq=False)
class SeedModel:
    """The model fitted with one grounding (one k-means seed; seed None for the uniform grid)."""

    seed: int | None
    grounding: Grounding
    estimate: MDPEstimate
    solution: Solution
    threshold: Threshold

    def table_policy(self, features: tuple[str, ...]) -> TablePolicy:
        """The optimal action of the nearest grounded state (dead-end states left out)."""
        return TablePolicy.of_states(self.grounding, self.solution.policy, features)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: P as [action][state][state], R as [state][action] (see FittedModel)."""
        return self.grounding.to_dict() | {
            "seed": self.seed,
            "counts": self.estimate.counts.tolist(),
            "P": to_json(self.estimate.transition),
            "R": to_json(self.estimate.reward),
            "available": self.estimate.available.tolist(),
            "masked_pairs": [list(pair) for pair in self.estimate.masked_pairs],
            "dead_end_states": list(self.estimate.dead_end_states),
            "dropped_transitions": self.estimate.dropped_transitions,
            "initial_state": self.estimate.initial_state,
            "policy": self.solution.policy.tolist(),
            "gain": to_json(self.solution.gain),
            "gain_by_state": to_json(self.solution.gain_by_state),
            "bias": to_json(self.solution.bias),
            "iterations": self.solution.iterations,
            "n_recurrent_classes": self.solution.n_recurrent_classes,
            "theta": to_json(self.threshold.theta),
            "is_threshold": self.threshold.is_threshold,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SeedModel:
        return cls(
            seed=data["seed"],
            grounding=Grounding.from_dict(data),
            estimate=MDPEstimate(
                counts=np.asarray(data["counts"], dtype=int),
                transition=array_from_json(data["P"]),
                reward=array_from_json(data["R"]),
                available=np.asarray(data["available"], dtype=bool),
                initial_state=data["initial_state"],
                dropped_transitions=data["dropped_transitions"],
            ),
            solution=Solution(
                policy=np.asarray(data["policy"], dtype=int),
                gain=from_json(data["gain"]),
                gain_by_state=array_from_json(data["gain_by_state"]),
                bias=array_from_json(data["bias"]),
                iterations=data["iterations"],
                n_recurrent_classes=data["n_recurrent_classes"],
            ),
            threshold=Threshold(from_json(data["theta"]), data["is_threshold"]),
        )


@dataclass(frozen=True, eq=False)
class FittedModel:
    """The fitted models for one cost multiplier α, one per grounding seed.

    One rule for averaging over seeds, for both θ and R̂: the mean over all seeds. A seed is not
    dropped for disagreeing: where a seed's policy is not a single threshold, the seeds do not
    agree on one, and θ is undefined rather than the mean of the seeds that happen to agree.

    theta: the mean of the seeds' thresholds θ (px), as in the paper, when every seed's policy is
        a single threshold; NaN ("no single threshold") otherwise. IEEE arithmetic, so θ = +∞ if
        any seed's is +∞ (a1 everywhere), NaN if +∞ and −∞ both occur.
    features: the names of the feature columns the states are grounded in (H̄ first); a policy
        over more than H̄ is never a threshold on H̄.
    r_hat: R̂, the mean over seeds of the predicted gain from the rest state (px per revolution).
    """

    alpha: float
    costs: tuple[float, ...] | None
    n_transitions: int
    seed_models: tuple[SeedModel, ...]
    theta: float
    r_hat: float
    features: tuple[str, ...] = ("h_bar",)

    @property
    def n_states(self) -> int:
        return self.seed_models[0].grounding.n_states

    @property
    def method(self) -> GroundingMethod:
        return self.seed_models[0].grounding.method

    @property
    def is_threshold(self) -> bool:
        """Whether the model's controller is the paper's threshold rule on H̄ (θ is a number)."""
        return not math.isnan(self.theta)

    def policy(self) -> ThresholdPolicy | TablePolicy:
        """The model as a runnable controller, the one the CLI, the API and reproduce all run:
        the paper's a1 while H̄ < θ or, with no single threshold (θ NaN, and always over more
        than H̄), the first seed's nearest-centre table (scaler, centres, action per state)."""
        if self.is_threshold:
            return ThresholdPolicy(self.theta)
        return self.seed_models[0].table_policy(self.features)

    @property
    def policy_r_hat(self) -> float:
        """R̂ of the controller `policy` runs: the seeds' mean, or the first seed's for a table."""
        return self.r_hat if self.is_threshold else self.seed_models[0].solution.gain

    def state_of(self, features: np.ndarray) -> int:
        """The first seed's grounded state of a revolution's features (d,), as the UI shows it."""
        grounding = self.seed_models[0].grounding
        return int(grounding.assign(np.asarray(features, dtype=float).reshape(1, -1))[0])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: ±∞ as the strings "inf" / "-inf", NaN (and unavailable R) as null."""
        return {
            "alpha": self.alpha,
            "costs": None if self.costs is None else list(self.costs),
            "n_transitions": self.n_transitions,
            "n_states": self.n_states,
            "method": self.method,
            "features": list(self.features),
            "theta": to_json(self.theta),
            "r_hat": to_json(self.r_hat),
            "seed_models": [model.to_dict() for model in self.seed_models],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FittedModel:
        return cls(
            alpha=data["alpha"],
            costs=None if data["costs"] is None else tuple(data["costs"]),
            n_transitions=data["n_transitions"],
            seed_models=tuple(SeedModel.from_dict(model) for model in data["seed_models"]),
            theta=from_json(data["theta"]),
            r_hat=from_json(data["r_hat"]),
            features=tuple(data.get("features", ("h_bar",))),
        )


def fit_model(
    transitions: TransitionSet,
    alpha: float,
    n_states: int = 10,
    method: GroundingMethod = "kmeans",
    seeds: tuple[int, ...] = PAPER_SEEDS,
    n_init: int = PAPER_N_INIT,
    costs: tuple[float, ...] | None = None,
    rest_features: np.ndarray | None = None,
    min_count: int = MIN_COUNT,
    progress: Progress = SILENT,
    features: tuple[str, ...] = ("h_bar",),
) -> FittedModel:
    """Fit the average-reward MDP of the usable transitions for cost multiplier α ≥ 0.

    costs: C(a) per action index (notches per revolution); None (the default) uses each
        revolution's recorded cost, which is what a run's C̄ and R̄ average: the rig file's
        `[actions] a1_cost` then reaches R̂ as it reaches R̄. rest_features: (d,) features of
        the ball at rest, whose state is the initial state; None takes the mean start of each
        run's first usable transition. The uniform grid has no seed, so it yields a single
        SeedModel (seed None); k-means in one dimension is exact (`ground`), so every seed's
        SeedModel is the first's, fitted once.
        min_count: fewest transitions from which an (s, a) pair is estimated (see MIN_COUNT).
        progress: a phase "fit" of three stages per grounding (ground, estimate, solve).
        features: the names of the transitions' d feature columns, H̄ ("h_bar") first; the
        product grounding pairs k-means states with the values of "prev_action".
    """
    check_fit_size(n_states, len(seeds) if method != "uniform" else 1)
    names = tuple(features)
    if len(names) != transitions.n_features or names[0] != "h_bar":
        raise FitInputError(
            "features",
            f"features {names} must name the {transitions.n_features} columns, h_bar first",
        )
    exact = names.index("prev_action") if "prev_action" in names else None
    usable = transitions.usable_to_fit()
    start = transitions.start[usable]
    features = transitions.features[usable]
    action = transitions.action[usable]
    n_actions = len(costs) if costs is not None else max(N_ACTIONS, int(action.max()) + 1)
    if action.max() >= n_actions:
        raise FitInputError("costs", f"action index {action.max()} has no cost in costs={costs}")
    cost = np.asarray(costs, dtype=float)[action] if costs is not None else transitions.cost[usable]
    rest = _rest_features(transitions, usable) if rest_features is None else rest_features
    rest = as_feature_rows(np.asarray(rest, dtype=float).reshape(1, -1))
    if rest.shape[1] != transitions.n_features:
        raise FitInputError(
            "rest_features", f"rest_features must have {transitions.n_features} features"
        )

    seed_models: list[SeedModel] = []
    grounding_seeds = seeds if method != "uniform" else (None,)
    progress.start("fit", 3 * len(grounding_seeds))
    for seed in grounding_seeds:
        name = "uniform grid" if seed is None else f"seed {seed}"
        if seed_models and is_exact(method, names):  # the first seed's model, found again
            first = seed_models[0]
            grounding = replace(first.grounding, seed=seed)
            seed_models.append(replace(first, seed=seed, grounding=grounding))
            same = f"{name}: the states of seed {first.seed} (exact k-means in one dimension)"
            progress.advance(3, stage=same)
            continue
        grounding = ground(start, n_states, method, 0 if seed is None else seed, n_init, exact)
        progress.advance(stage=f"{name}: grounded {n_states} states")
        estimate = estimate_mdp(
            grounding.assign(start),
            action,
            grounding.assign(features),
            features[:, 0],
            cost,
            alpha,
            n_states,
            n_actions,
            int(grounding.assign(rest)[0]),
            min_count,
        )
        progress.advance(stage=f"{name}: estimated the MDP")
        solution = solve_average_reward(
            estimate.transition, estimate.reward, estimate.available, estimate.initial_state
        )
        threshold = (
            extract_threshold(grounding.centers[:, 0], solution.policy)
            if grounding.centers.shape[1] == 1
            else NOT_A_THRESHOLD
        )
        progress.advance(stage=f"{name}: solved by policy iteration")
        seed_models.append(SeedModel(seed, grounding, estimate, solution, threshold))

    return FittedModel(
        alpha=float(alpha),
        costs=None if costs is None else tuple(float(c) for c in costs),
        n_transitions=int(usable.sum()),
        seed_models=tuple(seed_models),
        theta=mean_theta([m.threshold for m in seed_models]),
        r_hat=float(np.mean([m.solution.gain for m in seed_models])),
        features=names,
    )


def mean_theta(thresholds: Sequence[Threshold]) -> float:
    """The seeds' mean θ when every seed's policy is a single threshold, else NaN (FittedModel)."""
    if not all(t.is_threshold for t in thresholds):
        return math.nan
    return float(np.mean([t.theta for t in thresholds]))


def _rest_features(transitions: TransitionSet, usable: np.ndarray) -> np.ndarray:
    """(d,) mean start features of each run's first usable transition: runs begin at rest."""
    rows = np.flatnonzero(usable)
    order = np.lexsort((transitions.index[rows], transitions.run[rows]))
    rows = rows[order]
    first = rows[np.r_[True, transitions.run[rows][1:] != transitions.run[rows][:-1]]]
    return transitions.start[first].mean(axis=0)
