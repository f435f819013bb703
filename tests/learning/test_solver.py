"""Policy iteration against hand-solved MDPs and against brute-force enumeration of policies."""

import itertools

import numpy as np
import pytest

from app.learning.solver import solve_average_reward


def cesaro_gain(p: np.ndarray, r: np.ndarray) -> np.ndarray:
    """(S,) gain of a fixed chain from each state: P* r, P* the limit of the lazy chain's powers.

    The lazy chain (I + P) / 2 is aperiodic with the same Cesàro limit P* as P; squaring it
    2⁶⁰ times (renormalising rows against round-off) is independent of the solver's linear systems.
    """
    m = (np.eye(p.shape[0]) + p) / 2.0
    for _ in range(60):
        m = m @ m
        m /= m.sum(axis=1, keepdims=True)
    return m @ r


def best_gain_by_enumeration(transition, reward, available) -> np.ndarray:
    n_states = available.shape[0]
    choices = [np.flatnonzero(available[s]) for s in range(n_states)]
    best = np.full(n_states, -np.inf)
    for policy in itertools.product(*choices):
        policy = np.array(policy)
        rows = np.arange(n_states)
        best = np.maximum(best, cesaro_gain(transition[policy, rows], reward[rows, policy]))
    return best


def random_mdp(rng: np.random.Generator, tie_rewards: bool):
    n_states = int(rng.integers(2, 7))
    n_actions = 2
    available = rng.random((n_states, n_actions)) < 0.7
    available[np.arange(n_states), rng.integers(0, n_actions, n_states)] = True
    transition = np.zeros((n_actions, n_states, n_states))
    absorbing = rng.random(n_states) < 0.25
    for s, a in zip(*np.nonzero(available), strict=True):
        if absorbing[s]:
            transition[a, s, s] = 1.0
            continue
        support = rng.random(n_states) < rng.uniform(0.2, 0.7)
        support[rng.integers(n_states)] = True
        weights = np.where(support, rng.random(n_states), 0.0) + 1e-12 * support
        transition[a, s] = weights / weights.sum()
    if tie_rewards:
        reward = rng.integers(0, 3, (n_states, n_actions)).astype(float)
    else:
        reward = rng.normal(0.0, 10.0, (n_states, n_actions))
    reward[~available] = np.nan
    return transition, reward, available, int(rng.integers(n_states))


def test_two_state_chain_solved_by_hand():
    # State 0 "low", state 1 "high". a0 is free and drops high → low with probability 0.5;
    # a1 costs and lifts low → high with probability 0.8 and keeps high.
    transition = np.array(
        [
            [[1.0, 0.0], [0.5, 0.5]],  # a0
            [[0.2, 0.8], [0.0, 1.0]],  # a1
        ]
    )
    reward = np.array([[0.0, -1.0], [10.0, 6.0]])
    available = np.ones((2, 2), dtype=bool)
    solution = solve_average_reward(transition, reward, available, initial_state=0)
    # Policy (a1, a0): stationary π = (0.5 / 1.3, 0.8 / 1.3), gain = (−0.5 + 8) / 1.3 = 5.769;
    # (a1, a1) reaches high forever: gain 6; (a0, ·) stays low: gain 0.
    assert solution.policy.tolist() == [1, 1]
    assert solution.gain == pytest.approx(6.0)
    np.testing.assert_allclose(solution.gain_by_state, [6.0, 6.0])
    # State 1 is the only recurrent class, so h(1) = 0; h(0) = −1 − 6 + 0.2 h(0) → h(0) = −7 / 0.8.
    np.testing.assert_allclose(solution.bias, [-7.0 / 0.8, 0.0])

    reward[1, 1] = 5.0
    solution = solve_average_reward(transition, reward, available, initial_state=0)
    assert solution.policy.tolist() == [1, 0]
    assert solution.gain == pytest.approx(7.5 / 1.3)


def test_multichain_policy_gain_depends_on_start():
    # States 1 and 2 are absorbing with rewards 1 and 5; from 0 only a1 reaches the better one.
    transition = np.zeros((2, 3, 3))
    transition[0, 0, 1] = 1.0
    transition[1, 0, 2] = 1.0
    transition[:, 1, 1] = 1.0
    transition[:, 2, 2] = 1.0
    reward = np.array([[100.0, 0.0], [1.0, 1.0], [5.0, 5.0]])
    available = np.ones((3, 2), dtype=bool)
    solution = solve_average_reward(transition, reward, available, initial_state=0)
    assert solution.policy[0] == 1
    assert solution.gain == pytest.approx(5.0)
    np.testing.assert_allclose(solution.gain_by_state, [5.0, 1.0, 5.0])
    assert solution.n_recurrent_classes == 2


def test_masked_action_is_never_chosen():
    transition = np.zeros((2, 2, 2))
    transition[0] = [[1.0, 0.0], [1.0, 0.0]]
    transition[1, 0] = [0.0, 1.0]
    reward = np.array([[0.0, 1.0], [2.0, np.nan]])
    available = np.array([[True, True], [True, False]])
    solution = solve_average_reward(transition, reward, available, initial_state=1)
    assert solution.policy.tolist() == [1, 0]
    assert solution.gain == pytest.approx(1.5)


def test_dead_end_states_are_left_out():
    transition = np.zeros((2, 3, 3))
    transition[:, 0, 0] = 1.0
    transition[0, 1, 0] = 1.0
    reward = np.zeros((3, 2))
    available = np.array([[True, True], [True, False], [False, False]])
    solution = solve_average_reward(transition, reward, available, initial_state=0)
    assert solution.policy[2] == -1
    assert np.isnan(solution.gain_by_state[2])
    transition[0, 1] = [0.0, 0.0, 1.0]
    with pytest.raises(ValueError, match="without any available action"):
        solve_average_reward(transition, reward, available, initial_state=0)


def test_exactly_tied_actions_terminate_keeping_the_current_action():
    transition = np.ones((2, 4, 4)) / 4.0
    reward = np.ones((4, 2))
    available = np.ones((4, 2), dtype=bool)
    solution = solve_average_reward(transition, reward, available, initial_state=0)
    assert solution.iterations == 1
    assert solution.policy.tolist() == [0, 0, 0, 0]
    assert solution.gain == pytest.approx(1.0)


@pytest.mark.parametrize(
    "bad, match",
    [
        (lambda t, r, a: (t[:, :, :1], r, a), "shape"),
        (lambda t, r, a: (t * 2.0, r, a), "summing to 1"),
        (lambda t, r, a: (t, r * np.nan, a), "finite"),
        (lambda t, r, a: (t, r, a & False), "initial_state"),
    ],
)
def test_invalid_inputs_raise(bad, match):
    transition = np.ones((2, 2, 2)) / 2.0
    reward = np.zeros((2, 2))
    available = np.ones((2, 2), dtype=bool)
    with pytest.raises(ValueError, match=match):
        solve_average_reward(*bad(transition, reward, available), initial_state=0)


def test_random_mdps_match_enumeration_of_all_policies():
    rng = np.random.default_rng(20240611)
    n_multichain = 0
    for trial in range(300):
        transition, reward, available, initial_state = random_mdp(rng, tie_rewards=trial % 3 == 0)
        solution = solve_average_reward(transition, reward, available, initial_state)
        best = best_gain_by_enumeration(transition, reward, available)
        assert solution.gain == pytest.approx(best[initial_state], abs=1e-7), trial
        np.testing.assert_allclose(solution.gain_by_state, best, atol=1e-7, err_msg=str(trial))
        rows = np.arange(available.shape[0])
        assert np.all(available[rows, solution.policy])
        own = cesaro_gain(transition[solution.policy, rows], reward[rows, solution.policy])
        np.testing.assert_allclose(own, solution.gain_by_state, atol=1e-7)
        n_multichain += solution.n_recurrent_classes > 1
    assert n_multichain >= 30
