"""TransitionSet validation and construction from recorded runs."""

import numpy as np
import pytest

from app.learning.transitions import TransitionSet


def test_from_runs_makes_each_successor_the_next_start_within_a_run():
    transitions = TransitionSet.from_runs(
        [
            (np.array([3.0, 10.0, 20.0]), np.array([1, 1]), np.array([5.0, 5.0])),
            (np.array([4.0, 3.5]), np.array([0]), np.array([0.0])),
        ]
    )
    assert len(transitions) == 3
    assert transitions.n_features == 1
    np.testing.assert_array_equal(transitions.start[:, 0], [3.0, 10.0, 4.0])
    np.testing.assert_array_equal(transitions.features[:, 0], [10.0, 20.0, 3.5])
    np.testing.assert_array_equal(transitions.run, [0, 0, 1])
    np.testing.assert_array_equal(transitions.index, [0, 1, 0])
    assert transitions.usable().all()


def test_usable_excludes_invalid_revolutions_and_unknown_costs():
    transitions = TransitionSet(
        start=np.zeros((3, 2)),
        action=np.array([0, 1, 0]),
        features=np.array([[1.0, 0.0], [np.nan, np.nan], [2.0, 0.0]]),
        cost=np.array([0.0, 5.0, np.nan]),
        run=np.zeros(3),
        index=np.arange(3),
        valid=np.array([True, False, True]),
    )
    assert transitions.usable().tolist() == [True, False, False]


@pytest.mark.parametrize(
    "change, match",
    [
        ({"features": np.zeros((2, 2))}, "features shape"),
        ({"action": np.array([0, 1])}, "action must have shape"),
        ({"action": np.array([0, -1, 0])}, ">= 0"),
        ({"run": np.array([0.5, 0.0, 0.0])}, "integers"),
        ({"valid": np.array([1, 1, 1])}, "bool"),
        ({"start": np.array([np.nan, 0.0, 0.0])}, "non-finite"),
    ],
)
def test_invalid_columns_raise(change, match):
    columns = {
        "start": np.zeros(3),
        "action": np.array([0, 1, 0]),
        "features": np.ones(3),
        "cost": np.zeros(3),
        "run": np.zeros(3),
        "index": np.arange(3),
        "valid": np.ones(3, dtype=bool),
    }
    with pytest.raises(ValueError, match=match):
        TransitionSet(**(columns | change))


def test_from_runs_checks_lengths():
    with pytest.raises(ValueError, match="expected 3"):
        TransitionSet.from_runs([(np.zeros(2), np.array([0, 1]), np.zeros(2))])
