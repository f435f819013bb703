"""The optimism bonus: untried pairs are worth most, and the plan goes the way to them."""

import numpy as np
import pytest

from app.learning.exploration import exploration_bonus, optimistic_action, optimistic_values


def chain(n_states: int, tried: int) -> np.ndarray:
    """A chain where a1 moves one state up and a0 stays, every pair tried `tried` times except
    both actions of the last state, never tried."""
    counts = np.zeros((2, n_states, n_states), dtype=int)
    for s in range(n_states - 1):
        counts[0, s, s] = tried
        counts[1, s, s + 1] = tried
    return counts


def test_the_bonus_falls_as_a_pair_is_tried():
    bonus = exploration_bonus(np.array([[0, 1], [3, 100]]))
    assert bonus[0, 0] == 1.0 and bonus[0, 0] > bonus[0, 1] > bonus[1, 0] > bonus[1, 1]


def test_the_plan_leads_to_the_untried_state_from_anywhere():
    q = optimistic_values(chain(6, tried=20))
    assert all(np.argmax(q[s]) == 1 for s in range(5))  # a1, up the chain toward state 5
    assert q[0, 1] < q[4, 1]  # the nearer, the better
    assert q[5].max() == pytest.approx(1.0 / (1.0 - 0.9))  # an untried pair keeps its full bonus


def test_a_rarely_tried_action_is_preferred_in_its_state():
    counts = chain(3, tried=50)
    counts[:, 2, 2] = (50, 2)  # at the top, a1 barely tried
    q = optimistic_values(counts)
    assert np.argmax(q[2]) == 1 and np.argmax(q[1]) == 1


def test_ties_are_broken_at_random_but_repeatably():
    picks = {optimistic_action(np.array([1.0, 1.0]), np.random.default_rng(s)) for s in range(20)}
    assert picks == {0, 1}
    assert optimistic_action(np.array([0.5, 1.0]), np.random.default_rng(0)) == 1


@pytest.mark.parametrize(
    "counts, discount, message",
    [
        (np.zeros((2, 3, 4)), 0.9, "shape"),
        (-np.ones((2, 3, 3)), 0.9, "non-negative"),
        (np.zeros((2, 3, 3)), 1.0, "discount"),
    ],
)
def test_bad_input_is_refused(counts, discount, message):
    with pytest.raises(ValueError, match=message):
        optimistic_values(counts, discount)
