"""Fitted Q iteration on batches of small problems whose optimal average reward is known."""

from __future__ import annotations

import numpy as np
import pytest

from app.learning.errors import FitInputError
from app.learning.fitted_q import FittedQSettings, fitted_q
from app.learning.solver import solve_average_reward
from app.learning.synthetic import paper_like_transitions
from app.learning.transitions import TransitionSet
from tests.learning.test_model_free import policy_gain

COSTS = np.array([0.0, 1.0])


def height_mdp(seed: int, n_states: int = 6):
    """A unichain MDP whose reward is the paper's, the next state's height less α·C(a): every
    state has its own height, so the height alone tells the state."""
    rng = np.random.default_rng(seed)
    transition = rng.dirichlet(np.ones(n_states) * 0.5, size=(2, n_states)) + 1e-3
    transition /= transition.sum(axis=2, keepdims=True)
    heights = np.sort(rng.uniform(0.0, 30.0, n_states))
    return transition, heights


def batch(transition, heights, alpha_costs, steps: int, seed: int) -> TransitionSet:
    """One run of uniformly random actions through the MDP, recorded as transitions."""
    rng = np.random.default_rng(seed)
    states = [0]
    actions = rng.integers(2, size=steps)
    for action in actions:
        states.append(rng.choice(len(heights), p=transition[action, states[-1]]))
    return TransitionSet.from_runs([(heights[states], actions, alpha_costs[actions])])


@pytest.mark.parametrize("seed", range(5))
def test_from_random_actions_it_learns_a_policy_within_a_hair_of_the_optimal_gain(seed) -> None:
    transition, heights = height_mdp(seed)
    alpha = 3.0
    reward = transition @ heights - alpha * COSTS[:, None]  # (A, S): E[h(s′)] − α·C(a)
    optimal = solve_average_reward(transition, reward.T, np.ones((len(heights), 2), bool), 0)
    transitions = batch(transition, heights, COSTS, 3000, seed)
    policy = fitted_q(transitions, alpha, ("h_bar",), random_state=seed)
    learnt = np.array([policy.decide(np.array([h])) for h in heights])
    gap = optimal.gain - policy_gain(transition, reward.T, learnt)
    assert gap <= 0.015 * optimal.gain  # a one-step look-ahead misses by 5 % on seed 0


def test_on_the_paper_like_rig_it_swings_low_and_holds_high_and_never_pays_for_nothing() -> None:
    probing = [[1] * k + [0] * k + [1] * k + [0] * 10 for k in range(1, 11)]
    transitions = paper_like_transitions(probing * 4, random_state=1)
    policy = fitted_q(transitions, 1.0, ("h_bar",))
    assert policy.decide(np.array([5.0])) == 1  # at rest: a1 is what leaves it
    assert fitted_q(transitions, 100.0, ("h_bar",)).values(np.array([[20.0]])).argmax() == 0


def test_an_action_the_data_never_tried_is_never_chosen() -> None:
    transitions = paper_like_transitions([[0] * 200], random_state=0)  # a0 only: the ball rests
    policy = fitted_q(transitions, 0.0, ("h_bar",), FittedQSettings(iterations=5))
    assert {policy.decide(np.array([h])) for h in (0.0, 3.0, 25.0)} == {0}
    assert np.isneginf(policy.values(np.array([[3.0]]))[0, 1])


def test_features_that_do_not_name_the_columns_are_refused_naming_the_field() -> None:
    transitions = paper_like_transitions([[1, 0] * 20])
    with pytest.raises(FitInputError) as refused:
        fitted_q(transitions, 1.0, ("h_bar", "h_std"))
    assert refused.value.field == "features"
    with pytest.raises(ValueError, match="at least 1"):
        FittedQSettings(min_leaf=0)
