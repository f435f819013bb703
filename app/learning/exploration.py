"""Directed exploration: an optimism bonus for rarely tried state–action pairs, planned through
the counted model (MBIE-EB, Strehl & Littman 2008), so the rig is driven to where it knows least.

The probing schedule was designed around H̄ (paper, section 4); a richer state needs data where
its own states are rare, and only a model of those states knows where that is.
"""

from __future__ import annotations

import numpy as np

# How far ahead the bonus is planned: a pair five revolutions away counts 0.9⁵ ≈ 0.6 of one here.
BONUS_DISCOUNT = 0.9
VALUE_TOLERANCE = 1e-6
MAX_VALUE_ITERATIONS = 2000


def exploration_bonus(tried: np.ndarray) -> np.ndarray:
    """1 / √(1 + n(s, a)): the width of a confidence interval on what (s, a) does, up to a
    constant (S, A); 1 for a pair never tried."""
    return 1.0 / np.sqrt(1.0 + np.asarray(tried, dtype=float))


def optimistic_values(counts: np.ndarray, discount: float = BONUS_DISCOUNT) -> np.ndarray:
    """Q (S, A) of the bonus MDP by value iteration: reward `exploration_bonus`, transitions
    P[a, s, ·] = N[a, s, ·] / n(s, a), and an untried pair a self-loop, so it keeps its full bonus
    (optimism where there is no data).

    counts: (A, S, S) int N[a, s, s'] of the transitions seen; discount in [0, 1).
    """
    counts = np.asarray(counts, dtype=float)
    if counts.ndim != 3 or counts.shape[1] != counts.shape[2] or np.any(counts < 0):
        raise ValueError(f"counts must be non-negative with shape (A, S, S), got {counts.shape}")
    if not 0.0 <= discount < 1.0:
        raise ValueError(f"discount must lie in [0, 1), got {discount}")
    n_states = counts.shape[1]
    tried = counts.sum(axis=2)  # (A, S)
    transition = np.divide(
        counts, tried[:, :, None], out=np.zeros_like(counts), where=tried[:, :, None] > 0
    )
    untried = tried == 0
    transition[untried] = np.eye(n_states)[np.nonzero(untried)[1]]
    bonus = exploration_bonus(tried.T)
    values = np.zeros(n_states)
    for _ in range(MAX_VALUE_ITERATIONS):
        q = bonus + discount * (transition @ values).T
        best = q.max(axis=1)
        if np.max(np.abs(best - values)) < VALUE_TOLERANCE:
            return q
        values = best
    return q


def optimistic_action(q_of_state: np.ndarray, rng: np.random.Generator) -> int:
    """The action of the highest optimistic value, ties broken at random (untried states)."""
    q = np.asarray(q_of_state, dtype=float)
    return int(rng.choice(np.flatnonzero(q >= q.max() - VALUE_TOLERANCE)))
