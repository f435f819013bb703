"""Evaluations on common random numbers: the same policy scores the same; others differ."""

import math

import numpy as np

from app.experiments.reproduce import refined_thresholds
from app.experiments.runs import EVALUATION_RUN, Evaluation, evaluate, evaluate_many, run_seed
from app.learning import ThresholdPolicy


def test_equal_policies_score_the_same_and_match_a_single_evaluation():
    low, high = ThresholdPolicy(10.0), ThresholdPolicy(27.0)
    results = evaluate_many([high, low, ThresholdPolicy(27.0)], revolutions=12, workers=1)
    assert results[0] is results[2]
    alone = evaluate(high, revolutions=12, seed=run_seed(0, EVALUATION_RUN))
    np.testing.assert_array_equal(results[0].h_bars, alone.h_bars)
    np.testing.assert_array_equal(results[0].actions, alone.actions)
    assert not np.array_equal(results[1].actions, results[0].actions)


def test_the_oracle_is_refined_between_each_alphas_best_threshold_and_its_neighbours():
    def scoring(h_bar: float, c_bar: float) -> Evaluation:
        empty = np.zeros(0)
        return Evaluation(np.full(4, h_bar), np.ones(4), np.full(4, c_bar), empty, empty)

    # α = 0 is best at +∞ (nothing to refine), α = 1 and α = 2 at θ = 20.
    oracle = {
        10.0: scoring(10.0, 1.0),
        20.0: scoring(20.0, 2.0),
        30.0: scoring(21.9, 5.0),
        math.inf: scoring(22.0, 5.0),
    }
    assert refined_thresholds(oracle, 3) == [12.5, 15.0, 17.5, 22.5, 25.0, 27.5]
    # At the edge of the grid, only the side that has a neighbour.
    oracle[10.0] = scoring(21.0, 0.0)
    assert refined_thresholds(oracle, 1) == [15.0]
