"""Decision rules and the measured-performance summary."""

import math

import numpy as np
import pytest

from app.learning.evaluation import summarize
from app.learning.grounding import Grounding
from app.learning.policies import ConstantPolicy, TablePolicy, ThresholdPolicy


def test_threshold_policy_applies_a1_below_theta():
    policy = ThresholdPolicy(27.0)
    assert policy.decide(np.array([26.9, 100.0])) == 1
    assert policy.decide(np.array([27.0])) == 0
    assert ThresholdPolicy(math.inf).decide(np.array([1e9])) == 1
    assert ThresholdPolicy(-math.inf).decide(np.array([-1e9])) == 0
    with pytest.raises(ValueError, match="NaN"):
        ThresholdPolicy(math.nan)


def test_table_policy_uses_the_nearest_centre():
    grounding = Grounding(np.array([[5.0], [20.0], [28.0]]), "kmeans")
    policy = TablePolicy(grounding, np.array([1, 1, 0]))
    assert policy.decide(np.array([12.0])) == 1
    assert policy.decide(np.array([24.5, 3.0])) == 0
    with pytest.raises(ValueError, match="action"):
        TablePolicy(Grounding(np.array([[5.0]]), "kmeans"), np.array([1, 0]))


def test_table_policy_measures_distance_in_standardised_units():
    """H̄ spans px, the phase's sine spans ±1: unscaled, H̄ alone would decide."""
    centers = np.array([[10.0, -0.9], [14.0, 0.9]])
    raw = TablePolicy(Grounding(centers, "kmeans"), np.array([1, 0]), ("h_bar", "phase_sin"))
    scaled = TablePolicy(
        Grounding(centers, "kmeans", mean=np.array([12.0, 0.0]), scale=np.array([5.0, 0.5])),
        np.array([1, 0]),
        ("h_bar", "phase_sin"),
    )
    point = np.array([11.0, 0.8])  # nearer state 0 in px, nearer state 1 in phase
    assert raw.decide(point) == 1 and scaled.decide(point) == 0
    assert scaled.features == ("h_bar", "phase_sin")


def test_table_policy_of_states_leaves_out_dead_ends():
    grounding = Grounding(np.array([[5.0], [20.0], [28.0]]), "kmeans")
    policy = TablePolicy.of_states(grounding, np.array([1, -1, 0]), ("h_bar",))
    assert policy.grounding.n_states == 2
    assert policy.decide(np.array([15.0])) == 1
    assert policy.decide(np.array([19.0])) == 0  # the dead end at 20 px is never chosen


def test_constant_policy():
    assert ConstantPolicy(1).decide(np.array([40.0])) == 1
    with pytest.raises(ValueError):
        ConstantPolicy(-1)


def test_summarize_computes_r_bar():
    summary = summarize(np.array([20.0, 30.0]), np.array([5.0, 0.0]), alpha=2.0)
    assert (summary.h_bar, summary.c_bar, summary.r_bar, summary.revolutions) == (
        25.0,
        2.5,
        20.0,
        2,
    )
    with pytest.raises(ValueError, match="shape"):
        summarize(np.ones(2), np.ones(3), 1.0)
    with pytest.raises(ValueError, match="non-empty"):
        summarize(np.array([]), np.array([]), 1.0)
