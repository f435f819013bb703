"""Richer features through the real loop on the simulated rig: recorded, fitted, and run."""

import itertools

import numpy as np
import pytest

from app.control.programs import Mode, PolicyProgram, ScheduleProgram
from app.control.schedules import paper_schedule
from app.experiments.dataset import transitions_from_revolutions
from app.learning import Grounding, TablePolicy, fit_model
from app.rig.simulate import sim_session
from app.vision.features import FEATURE_NAMES, feature_columns

FEATURES = feature_columns(["prev_action"])
SCHEDULE = paper_schedule(1, 1, 10)[0]


@pytest.fixture(scope="module")
def explored():
    return sim_session(seed=5).run(ScheduleProgram(SCHEDULE))


def test_the_loop_records_every_feature_of_a_revolution(explored):
    assert [r.action for r in explored] == SCHEDULE
    for before, revolution in itertools.pairwise(explored):
        assert revolution.start is before.features
        assert revolution.features.prev_action == (1.0 if revolution.action == "a1" else 0.0)
    valid = [r.features for r in explored if r.features.valid]
    vectors = np.array([f.vector(FEATURE_NAMES) for f in valid])
    assert np.all(np.isfinite(vectors))
    np.testing.assert_allclose(np.hypot(vectors[:, 2], vectors[:, 3]), 1.0)
    high = [f for f in valid if f.h_bar > 20.0]
    phases = np.arctan2([f.phase_sin for f in high], [f.phase_cos for f in high])
    assert np.ptp(phases) > 1.0  # the ball is seen at different phases of its orbit


def run_and_check(policy: TablePolicy, seed: int) -> list[int]:
    """Run the policy for 40 revolutions; each action must be its decision on the features."""
    done = sim_session(seed=seed).run(PolicyProgram(policy, revolutions=40, mode=Mode.EVALUATION))
    assert len(done) == 40
    decided = [policy.decide(np.array(r.start.vector(FEATURES))) for r in done if r.start.valid]
    ran = [1 if r.action == "a1" else 0 for r in done if r.start.valid]
    assert ran == decided and len(ran) >= 38
    return ran


def test_a_fitted_nearest_centre_policy_runs_in_the_loop(explored):
    transitions = transitions_from_revolutions([explored], FEATURES)
    model = fit_model(transitions, 1.0, 8, "product", seeds=(0,), features=FEATURES)
    policy = model.policy()
    assert isinstance(policy, TablePolicy) and policy.features == FEATURES
    run_and_check(policy, seed=11)


def test_the_loop_feeds_a_table_the_previous_action():
    """High after a1: coast; high after a0: drive. The previous action alone tells them apart."""
    grounding = Grounding(
        np.array([[5.0, 0.0], [5.0, 1.0], [28.0, 0.0], [28.0, 1.0]]),
        "product",
        mean=np.array([16.0, 0.5]),
        scale=np.array([10.0, 0.5]),
        exact_column=1,
    )
    ran = run_and_check(TablePolicy(grounding, np.array([1, 1, 1, 0]), FEATURES), seed=12)
    coasts = [i for i, action in enumerate(ran) if action == 0]
    assert len(coasts) >= 5  # in orbit it coasts, and only ever right after driving
    assert all(i > 0 and ran[i - 1] == 1 for i in coasts)
