"""Frequency-count estimation of P and R, masking and dead-end pruning."""

import numpy as np
import pytest

from app.control.schedules import probing_run
from app.learning.estimation import estimate_mdp
from app.learning.grounding import ground
from app.learning.synthetic import paper_like_transitions


def test_counts_and_frequencies_match_the_data():
    start = np.array([0, 0, 0, 1, 1, 0])
    action = np.array([1, 1, 1, 0, 0, 0])
    successor = np.array([1, 1, 0, 0, 1, 0])
    h_bar = np.array([10.0, 12.0, 2.0, 3.0, 11.0, 1.0])
    cost = 5.0 * action
    estimate = estimate_mdp(start, action, successor, h_bar, cost, 2.0, 2, 2, initial_state=0)
    expected = np.zeros((2, 2, 2), dtype=int)
    for s, a, s_next in zip(start, action, successor, strict=True):
        expected[a, s, s_next] += 1
    np.testing.assert_array_equal(estimate.counts, expected)
    np.testing.assert_allclose(estimate.transition[1, 0], [1 / 3, 2 / 3])
    np.testing.assert_allclose(estimate.transition[0, 1], [0.5, 0.5])
    np.testing.assert_array_equal(estimate.transition[1, 1], [0.0, 0.0])
    assert estimate.reward[0, 1] == pytest.approx(8.0 - 2.0 * 5.0)
    assert estimate.reward[1, 0] == pytest.approx(7.0)
    assert np.isnan(estimate.reward[1, 1])
    assert estimate.masked_pairs == ((1, 1),)
    assert estimate.dead_end_states == ()
    assert estimate.dropped_transitions == 0


def test_paper_like_data_give_stochastic_rows_and_successors_from_the_next_start():
    transitions = paper_like_transitions([probing_run(range(1, 7))] * 3, random_state=4)
    grounding = ground(transitions.start, n_states=8, seed=0)
    labels = grounding.assign(transitions.start)
    successors = grounding.assign(transitions.features)
    same_run = transitions.run[1:] == transitions.run[:-1]
    np.testing.assert_array_equal(successors[:-1][same_run], labels[1:][same_run])
    estimate = estimate_mdp(
        labels,
        transitions.action,
        successors,
        transitions.features[:, 0],
        transitions.cost,
        1.0,
        8,
        2,
        initial_state=0,
    )
    assert estimate.counts.sum() == len(transitions)
    sums = estimate.transition.sum(axis=2).T
    np.testing.assert_allclose(sums[estimate.available], 1.0)
    np.testing.assert_array_equal(sums[~estimate.available], 0.0)


def test_transitions_into_dead_end_states_are_pruned_iteratively():
    # State 2 has no data; the only transition out of state 1 leads into it, so state 1 becomes a
    # dead end too and the transition 0 → 1 goes as well.
    start = np.array([0, 0, 1])
    action = np.array([0, 1, 0])
    successor = np.array([0, 1, 2])
    estimate = estimate_mdp(start, action, successor, np.ones(3), np.zeros(3), 0.0, 3, 2, 0)
    assert estimate.dropped_transitions == 2
    assert estimate.dead_end_states == (1, 2)
    assert estimate.available.tolist() == [[True, False], [False, False], [False, False]]
    assert estimate.counts.sum() == 1


def test_initial_state_without_data_raises():
    with pytest.raises(ValueError, match="ball at rest"):
        estimate_mdp(np.array([0]), np.array([0]), np.array([0]), [1.0], [0.0], 0.0, 2, 2, 1)


@pytest.mark.parametrize(
    "change, match",
    [
        ({"action": np.array([0, 2])}, r"action values"),
        ({"successor_state": np.array([0])}, "successor_state must have shape"),
        ({"alpha": -1.0}, "alpha"),
        ({"h_bar": np.array([np.inf, 0.0])}, "finite"),
    ],
)
def test_invalid_inputs_raise(change, match):
    arguments = {
        "start_state": np.array([0, 1]),
        "action": np.array([0, 1]),
        "successor_state": np.array([1, 0]),
        "h_bar": np.array([1.0, 2.0]),
        "cost": np.array([0.0, 5.0]),
        "alpha": 1.0,
        "n_states": 2,
        "n_actions": 2,
        "initial_state": 0,
    }
    with pytest.raises(ValueError, match=match):
        estimate_mdp(**(arguments | change))


def test_pairs_tried_too_rarely_are_masked_and_not_counted():
    """One lucky a0 sample must not become a certain transition the solver can exploit."""
    start = np.array([0, 0, 0, 1, 1, 1, 1])
    action = np.array([1, 1, 1, 1, 1, 1, 0])
    successor = np.array([1, 1, 1, 1, 0, 1, 1])
    h_bar = np.array([20.0, 21.0, 19.0, 27.0, 12.0, 28.0, 28.0])
    estimate = estimate_mdp(start, action, successor, h_bar, np.full(7, 5.0), 1.0, 2, 2, 0, 3)
    assert (1, 0) in estimate.masked_pairs and not estimate.available[1, 0]
    assert estimate.counts[0].sum() == 0 and estimate.dropped_transitions == 1
    assert estimate.available[1, 1] and estimate.counts[1, 1].sum() == 3
    # Where no action was tried often enough, what data there are still count.
    sparse = estimate_mdp(
        start[3:], action[3:], successor[3:], h_bar[3:], np.full(4, 5.0), 1.0, 2, 2, 1, 5
    )
    assert sparse.available[1].all() and sparse.counts[:, 1].sum() == 3
    assert sparse.dropped_transitions == 1  # the one into state 0, which has no data
    with pytest.raises(ValueError, match="min_count"):
        estimate_mdp(start, action, successor, h_bar, np.full(7, 5.0), 1.0, 2, 2, 0, 0)
