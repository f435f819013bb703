"""Extracting θ from a policy over states sorted by H̄."""

import math

import numpy as np
import pytest

from app.learning.threshold import extract_threshold

CENTERS = np.array([4.0, 10.0, 20.0, 26.0, 28.0])


def test_single_switch_is_halfway_between_the_centres():
    threshold = extract_threshold(CENTERS, np.array([1, 1, 1, 0, 0]))
    assert threshold.is_threshold
    assert threshold.theta == pytest.approx(23.0)


def test_a1_everywhere_is_plus_infinity_and_a0_everywhere_minus_infinity():
    assert extract_threshold(CENTERS, np.ones(5, dtype=int)).theta == math.inf
    assert extract_threshold(CENTERS, np.zeros(5, dtype=int)).theta == -math.inf


def test_dead_end_states_are_skipped():
    threshold = extract_threshold(CENTERS, np.array([1, 1, -1, 0, 0]))
    assert threshold.theta == pytest.approx(18.0)


@pytest.mark.parametrize("policy", [[0, 1, 1, 1, 1], [1, 0, 1, 0, 0], [1, 1, 2, 0, 0]])
def test_other_policies_are_reported_as_not_a_threshold(policy):
    threshold = extract_threshold(CENTERS, np.array(policy))
    assert not threshold.is_threshold
    assert math.isnan(threshold.theta)


def test_unsorted_centres_raise():
    with pytest.raises(ValueError, match="ascending"):
        extract_threshold(CENTERS[::-1], np.ones(5, dtype=int))
