"""Average-reward policy iteration for multichain MDPs (Puterman 1994, section 9.2).

The server imports this module for `Solution` (a stored model's), never to solve: SciPy is
imported by the solver's functions, so the server does not carry it (as app.learning.grounding).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import scipy.sparse


@dataclass(frozen=True, eq=False)
class Solution:
    """A gain-optimal policy of an S-state MDP.

    policy: (S,) int optimal action per state; -1 in dead-end states (no available action).
    gain: ρ, the long-run average reward per revolution from the initial state (px).
    gain_by_state: (S,) the gain from each start state (the chain may be multichain); NaN in
        dead-end states.
    bias: (S,) the relative value h, normalised to 0 at the lowest-numbered state of each
        recurrent class of the policy; NaN in dead-end states.
    iterations: policy-evaluation steps until no state could improve.
    n_recurrent_classes: closed communicating classes of the optimal policy's chain (1 = unichain).
    """

    policy: np.ndarray
    gain: float
    gain_by_state: np.ndarray
    bias: np.ndarray
    iterations: int
    n_recurrent_classes: int


def solve_average_reward(
    transition: np.ndarray,
    reward: np.ndarray,
    available: np.ndarray,
    initial_state: int,
    tol: float = 1e-9,
    max_iterations: int = 1000,
) -> Solution:
    """Maximise the average reward of the MDP by multichain policy iteration.

    transition: (A, S, S) P[a, s, s'], rows of available pairs summing to 1.
    reward: (S, A) R[s, a] per revolution (entries of unavailable pairs are ignored).
    available: (S, A) bool; states without any available action are dead ends and must not be
        reachable through an available pair.
    tol: relative tolerance; an action replaces the current one only if it is better by more than
        tol · (1 + max|R| + max|h|), so exactly tied actions never cause cycling.
    """
    import scipy.sparse  # only here and below: see the module's docstring

    transition = np.asarray(transition, dtype=float)
    reward = np.asarray(reward, dtype=float)
    available = np.asarray(available, dtype=bool)
    _validate(transition, reward, available, initial_state)
    live = np.flatnonzero(available.any(axis=1))
    n_actions = transition.shape[0]
    stacked = scipy.sparse.csr_matrix(transition[:, live][:, :, live].reshape(-1, live.size))
    r = np.where(available[live], reward[live], 0.0)
    allowed = available[live]
    rows = np.arange(live.size)
    scale = 1.0 + np.abs(r).max()

    policy = np.argmax(np.where(allowed, r, -np.inf), axis=1)
    iterations = 0
    while True:
        iterations += 1
        gain, bias, n_classes = _evaluate(stacked[policy * live.size + rows], r[rows, policy])
        threshold = tol * (scale + np.abs(bias).max())
        q_gain = np.where(allowed, (stacked @ gain).reshape(n_actions, -1).T, -np.inf)
        improved = _improve(policy, q_gain, threshold)
        if improved is None:
            q_bias = r + (stacked @ bias).reshape(n_actions, -1).T
            near_best = q_gain >= q_gain.max(axis=1, keepdims=True) - threshold
            improved = _improve(policy, np.where(near_best, q_bias, -np.inf), threshold)
        if improved is None:
            break
        if iterations == max_iterations:
            raise RuntimeError(f"policy iteration did not converge in {max_iterations} iterations")
        policy = improved

    n_states = available.shape[0]
    full_policy = np.full(n_states, -1)
    full_gain = np.full(n_states, np.nan)
    full_bias = np.full(n_states, np.nan)
    full_policy[live], full_gain[live], full_bias[live] = policy, gain, bias
    return Solution(
        policy=full_policy,
        gain=float(full_gain[initial_state]),
        gain_by_state=full_gain,
        bias=full_bias,
        iterations=iterations,
        n_recurrent_classes=n_classes,
    )


def _validate(
    transition: np.ndarray, reward: np.ndarray, available: np.ndarray, initial_state: int
) -> None:
    if transition.ndim != 3 or transition.shape[1] != transition.shape[2]:
        raise ValueError(f"transition must have shape (A, S, S), got {transition.shape}")
    n_actions, n_states, _ = transition.shape
    if reward.shape != (n_states, n_actions) or available.shape != (n_states, n_actions):
        raise ValueError(
            f"reward {reward.shape} and available {available.shape} must have shape "
            f"({n_states}, {n_actions})"
        )
    if not 0 <= initial_state < n_states or not available[initial_state].any():
        raise ValueError(f"initial_state {initial_state} must be a state with an available action")
    rows = transition.transpose(1, 0, 2)[available]
    if not np.all(np.isfinite(reward[available])):
        raise ValueError("reward must be finite for available pairs")
    if np.any(rows < 0) or not np.allclose(rows.sum(axis=1), 1.0, atol=1e-8):
        raise ValueError("transition rows of available pairs must be probabilities summing to 1")
    dead_ends = ~available.any(axis=1)
    if np.any(rows[:, dead_ends] > 0):
        raise ValueError("an available pair leads into a state without any available action")


def _improve(policy: np.ndarray, q: np.ndarray, threshold: float) -> np.ndarray | None:
    """The policy switched to argmax q where that beats the current action by > threshold."""
    rows = np.arange(policy.size)
    better = q.max(axis=1) > q[rows, policy] + threshold
    if not better.any():
        return None
    return np.where(better, np.argmax(q, axis=1), policy)


def _evaluate(p: scipy.sparse.csr_matrix, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Gain g, bias h and the number of recurrent classes of the chain (p (S, S), r (S,)).

    Solves (I − P) g = 0 and g + (I − P) h = r with h = 0 at the first (reference) state of each
    recurrent class: one block-diagonal system for all recurrent classes, where the reference
    state's column carries its class's gain instead of its bias, then one for the transient states.
    Both systems are assembled from P's nonzero entries, which keeps a small chain cheap.
    """
    import scipy.sparse.csgraph
    import scipy.sparse.linalg

    n = r.size
    _, component = scipy.sparse.csgraph.connected_components(p, directed=True, connection="strong")
    edges = p.tocoo()
    leaks = component[edges.row] != component[edges.col]
    is_transient = np.isin(component, component[edges.row[leaks]])
    recurrent, transient = np.flatnonzero(~is_transient), np.flatnonzero(is_transient)
    classes, first, class_of = np.unique(
        component[recurrent], return_index=True, return_inverse=True
    )
    m = recurrent.size
    position = np.empty(n, dtype=np.intp)  # index within its own group (recurrent or transient)
    position[recurrent] = np.arange(m)
    position[transient] = np.arange(transient.size)
    reference = first[class_of]
    is_reference = np.zeros(m, dtype=bool)
    is_reference[first] = True

    from_recurrent = ~is_transient[edges.row]  # a recurrent class has no edge leaving it
    row = position[edges.row[from_recurrent]]
    col = position[edges.col[from_recurrent]]
    data = edges.data[from_recurrent]
    kept = ~is_reference[col]
    diagonal = np.flatnonzero(~is_reference)
    system = _square(
        np.concatenate([-data[kept], np.ones(diagonal.size), np.ones(m)]),
        np.concatenate([row[kept], diagonal, np.arange(m)]),
        np.concatenate([col[kept], diagonal, reference]),
        m,
    )
    solution = scipy.sparse.linalg.splu(system).solve(r[recurrent])
    gain = np.zeros(n)
    bias = np.zeros(n)
    gain[recurrent] = solution[reference]
    bias[recurrent] = np.where(is_reference, 0.0, solution)
    if transient.size:
        t = transient.size
        from_transient = is_transient[edges.row]
        row = position[edges.row[from_transient]]
        target = edges.col[from_transient]
        data = edges.data[from_transient]
        to_transient = is_transient[target]
        leaving = _square(  # I − P restricted to the transient states
            np.concatenate([-data[to_transient], np.ones(t)]),
            np.concatenate([row[to_transient], np.arange(t)]),
            np.concatenate([position[target[to_transient]], np.arange(t)]),
            t,
        )
        factor = scipy.sparse.linalg.splu(leaving)
        into, weight = row[~to_transient], data[~to_transient]
        entering = target[~to_transient]
        gain[transient] = factor.solve(np.bincount(into, weight * gain[entering], minlength=t))
        bias_in = np.bincount(into, weight * bias[entering], minlength=t)
        bias[transient] = factor.solve(r[transient] - gain[transient] + bias_in)
    return gain, bias, classes.size


def _square(
    data: np.ndarray, rows: np.ndarray, cols: np.ndarray, size: int
) -> scipy.sparse.csc_matrix:
    """A (size, size) CSC matrix from triplets; repeated entries add up."""
    import scipy.sparse

    return scipy.sparse.csc_matrix((data, (rows, cols)), shape=(size, size))
