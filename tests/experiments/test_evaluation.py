"""Evaluations on common random numbers: the same policy scores the same; others differ."""

import numpy as np

from app.experiments.runs import EVALUATION_RUN, evaluate, evaluate_many, run_seed
from app.learning import ThresholdPolicy


def test_equal_policies_score_the_same_and_match_a_single_evaluation():
    low, high = ThresholdPolicy(10.0), ThresholdPolicy(27.0)
    results = evaluate_many([high, low, ThresholdPolicy(27.0)], revolutions=12, workers=1)
    assert results[0] is results[2]
    alone = evaluate(high, revolutions=12, seed=run_seed(0, EVALUATION_RUN))
    np.testing.assert_array_equal(results[0].h_bars, alone.h_bars)
    np.testing.assert_array_equal(results[0].actions, alone.actions)
    assert not np.array_equal(results[1].actions, results[0].actions)
