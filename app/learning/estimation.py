"""Estimating the MDP (P, R) of grounded states by frequency counting (paper, sections 3–4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class MDPEstimate:
    """A model with S states and A actions estimated from labelled transitions.

    counts: (A, S, S) int, N[a, s, s'] transitions from s to s' under a.
    transition: (A, S, S) float, P[a, s, s'] = N[a, s, s'] / Σ N[a, s, ·]; all-zero rows where
        (s, a) is unavailable.
    reward: (S, A) float, R[s, a] = mean of H̄ − α·C over the revolutions started in s under a
        (px per revolution); NaN where unavailable.
    available: (S, A) bool, True where (s, a) has at least `min_count` transitions, or has data
        and s has no action tried that often. An action is never available without data.
    initial_state: the state of the ball at rest.
    dropped_transitions: transitions not counted: those of masked (s, a) pairs and those that led
        into a dead-end state (one with no available action), repeated until none is left.
    """

    counts: np.ndarray
    transition: np.ndarray
    reward: np.ndarray
    available: np.ndarray
    initial_state: int
    dropped_transitions: int

    @property
    def n_states(self) -> int:
        return self.available.shape[0]

    @property
    def masked_pairs(self) -> tuple[tuple[int, int], ...]:
        """(state, action) pairs without (enough) data: the action is unavailable there."""
        return tuple((int(s), int(a)) for s, a in np.argwhere(~self.available))

    @property
    def dead_end_states(self) -> tuple[int, ...]:
        """States with no available action; no kept transition leads into them."""
        return tuple(int(s) for s in np.flatnonzero(~self.available.any(axis=1)))


def estimate_mdp(
    start_state: np.ndarray,
    action: np.ndarray,
    successor_state: np.ndarray,
    h_bar: np.ndarray,
    cost: np.ndarray,
    alpha: float,
    n_states: int,
    n_actions: int,
    initial_state: int,
    min_count: int = 1,
) -> MDPEstimate:
    """Count the n labelled transitions (start_state, action, successor_state), all (n,) int.

    h_bar: (n,) H̄ measured over each revolution (px); cost: (n,) its control cost C (notches);
    alpha: the cost multiplier α ≥ 0. min_count: fewest transitions from which (s, a) is
    estimated where s has an action tried that often; rarer pairs there are masked like those
    without data, their transitions not counted.
    Transitions into dead-end states are pruned (see MDPEstimate). Raises ValueError if the
    initial state is left without any available action.
    """
    start_state, action, successor_state = (
        np.asarray(x) for x in (start_state, action, successor_state)
    )
    h_bar, cost = np.asarray(h_bar, dtype=float), np.asarray(cost, dtype=float)
    n = start_state.shape[0]
    for name, array in (
        ("action", action),
        ("successor_state", successor_state),
        ("h_bar", h_bar),
        ("cost", cost),
    ):
        if array.shape != (n,):
            raise ValueError(f"{name} must have shape ({n},), got {array.shape}")
    if not np.isfinite(alpha) or alpha < 0:
        raise ValueError(f"alpha must be finite and >= 0, got {alpha}")
    if n_states < 1 or n_actions < 1:
        raise ValueError(f"need n_states, n_actions >= 1, got {n_states}, {n_actions}")
    for name, array, bound in (
        ("start_state", start_state, n_states),
        ("successor_state", successor_state, n_states),
        ("action", action, n_actions),
    ):
        if n and (array.min() < 0 or array.max() >= bound):
            raise ValueError(f"{name} values must lie in [0, {bound})")
    if not (np.all(np.isfinite(h_bar)) and np.all(np.isfinite(cost))):
        raise ValueError("h_bar and cost must be finite")
    if not 0 <= initial_state < n_states:
        raise ValueError(f"initial_state must lie in [0, {n_states}), got {initial_state}")

    if min_count < 1:
        raise ValueError(f"min_count must be at least 1, got {min_count}")
    pair = start_state * n_actions + action
    keep = np.ones(n, dtype=bool)
    while True:
        tried = np.bincount(pair[keep], minlength=n_states * n_actions).reshape(n_states, -1)
        enough = tried >= min_count
        # A rare action is masked only where the state has a better-tried one to fall back on.
        has_data = (enough | ((tried > 0) & ~enough.any(axis=1, keepdims=True))).reshape(-1)
        keep &= has_data[pair]
        live = has_data.reshape(n_states, n_actions).any(axis=1)
        into_dead_end = keep & ~live[successor_state]
        if not into_dead_end.any():
            break
        keep &= ~into_dead_end

    available = has_data.reshape(n_states, n_actions)
    if not available[initial_state].any():
        raise ValueError(
            f"the initial state {initial_state} (the ball at rest) has no recorded transitions"
        )
    flat = (action[keep] * n_states + start_state[keep]) * n_states + successor_state[keep]
    counts = np.bincount(flat, minlength=n_actions * n_states * n_states).reshape(
        n_actions, n_states, n_states
    )
    totals = counts.sum(axis=2, keepdims=True)
    transition = np.divide(counts, totals, out=np.zeros(counts.shape), where=totals > 0)
    reward_sum = np.bincount(
        pair[keep], weights=(h_bar - alpha * cost)[keep], minlength=n_states * n_actions
    ).reshape(n_states, n_actions)
    visits = totals[:, :, 0].T
    reward = np.divide(reward_sum, visits, out=np.full(reward_sum.shape, np.nan), where=visits > 0)
    return MDPEstimate(
        counts=counts,
        transition=transition,
        reward=reward,
        available=available,
        initial_state=int(initial_state),
        dropped_transitions=int(n - keep.sum()),
    )
