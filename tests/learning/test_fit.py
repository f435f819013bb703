"""The whole fit on synthetic, paper-like data: thresholds per α, k-means vs uniform grounding."""

import dataclasses
import json
import math
import pickle

import numpy as np
import pytest

from app.control.schedules import probing_run
from app.learning.errors import FitInputError
from app.learning.fit import MAX_SEEDS, MAX_STATES, FittedModel, fit_model, mean_theta
from app.learning.policies import TablePolicy, ThresholdPolicy
from app.learning.synthetic import paper_like_transitions
from app.learning.threshold import Threshold
from app.learning.transitions import TransitionSet


@pytest.fixture(scope="module")
def paper_like() -> TransitionSet:
    return paper_like_transitions([probing_run(range(1, 11))] * 6, random_state=0)


def test_policies_for_the_papers_cost_multipliers(paper_like):
    free, cheap, dear = (fit_model(paper_like, alpha) for alpha in (0.0, 1.0, 2.0))
    assert free.theta == math.inf
    for model in free.seed_models:
        assert np.all(model.solution.policy == 1)
    for model in (cheap, dear):
        assert all(seed.threshold.is_threshold for seed in model.seed_models)
        assert math.isfinite(model.theta)
    assert dear.theta <= cheap.theta
    assert free.r_hat > cheap.r_hat > dear.r_hat
    assert len(free.seed_models) == 5
    assert free.r_hat == pytest.approx(np.mean([m.solution.gain for m in free.seed_models]))
    assert cheap.policy().decide(np.array([cheap.theta - 1.0])) == 1


def test_seeds_start_from_the_rest_state(paper_like):
    model = fit_model(paper_like, 1.0, seeds=(0,), rest_features=np.array([3.0]))
    seed = model.seed_models[0]
    assert seed.estimate.initial_state == 0
    assert seed.solution.gain == pytest.approx(seed.solution.gain_by_state[0])
    assert fit_model(paper_like, 1.0, seeds=(0,)).seed_models[0].estimate.initial_state == 0


def test_uniform_grounding_fits_once(paper_like):
    model = fit_model(paper_like, 1.0, method="uniform")
    assert len(model.seed_models) == 1
    assert model.seed_models[0].seed is None
    assert model.method == "uniform"


def test_to_dict_is_json_and_round_trips(paper_like):
    model = fit_model(paper_like, 0.0, seeds=(0, 1))
    data = json.loads(json.dumps(model.to_dict(), allow_nan=False))
    assert data["theta"] == "inf"
    assert len(data["seed_models"][0]["P"]) == 2
    assert len(data["seed_models"][0]["R"][0]) == 2
    again = FittedModel.from_dict(data)
    assert again.theta == math.inf
    assert again.to_dict() == model.to_dict()
    np.testing.assert_array_equal(
        again.seed_models[1].estimate.counts, model.seed_models[1].estimate.counts
    )


def test_a_fit_learns_from_the_recorded_costs_not_the_papers():
    """A rig whose a1 costs 3 notches records 3: R̂ is predicted with 3, as its R̄ is measured."""
    cheap_a1 = paper_like_transitions([probing_run(range(1, 11))] * 6, a1_cost=3.0, random_state=0)
    recorded = fit_model(cheap_a1, 1.0, seeds=(0,))
    given = fit_model(cheap_a1, 1.0, seeds=(0,), costs=(0.0, 3.0))
    np.testing.assert_allclose(
        recorded.seed_models[0].estimate.reward, given.seed_models[0].estimate.reward
    )
    assert recorded.r_hat == pytest.approx(given.r_hat)
    assert recorded.r_hat > fit_model(cheap_a1, 1.0, seeds=(0,), costs=(0.0, 5.0)).r_hat
    assert recorded.costs is None


def test_a_fit_on_a0_alone_still_has_both_actions():
    idle = paper_like_transitions([["a0"] * 40], random_state=0)
    model = fit_model(idle, 1.0, n_states=2, seeds=(0,))
    estimate = model.seed_models[0].estimate
    assert estimate.transition.shape[0] == 2 and not estimate.available[:, 1].any()


def test_invalid_fits_raise(paper_like):
    with pytest.raises(ValueError, match="no cost"):
        fit_model(paper_like, 1.0, costs=(0.0,))
    with pytest.raises(ValueError, match="rest_features"):
        fit_model(paper_like, 1.0, rest_features=np.array([3.0, 1.0]))
    few = paper_like_transitions([probing_run(range(1, 3))], random_state=0)  # 29 transitions
    with pytest.raises(ValueError, match="distinct"):
        fit_model(few, 1.0, n_states=MAX_STATES)


@pytest.mark.parametrize(
    ("n_states", "seeds", "message"),
    [
        (MAX_STATES + 1, (0,), "n_states must be within 1..200"),
        (10, tuple(range(MAX_SEEDS + 1)), "need 1..20 seeds"),
        (101, tuple(range(10)), "1010 is more than the maximum of 1000"),
        (10, (), "need 1..20 seeds"),
    ],
)
def test_fits_past_the_size_bounds_are_refused_before_any_work(n_states, seeds, message):
    # The check comes before the data is looked at: 13 transitions get the size error, not theirs.
    tiny = paper_like_transitions([probing_run([1])], random_state=0)
    with pytest.raises(ValueError, match=message):
        fit_model(tiny, 1.0, n_states=n_states, seeds=seeds)


def held_out_rmse(model: FittedModel, test: TransitionSet) -> float:
    """RMS error (px) of E[H̄ next] = Σ P(s'|s, a)·centre(s') against the held-out H̄."""
    errors = []
    for seed in model.seed_models:
        states = seed.grounding.assign(test.start)
        known = seed.estimate.available[states, test.action]
        predicted = seed.estimate.transition[test.action, states] @ seed.grounding.centers[:, 0]
        errors.append(np.sqrt(np.mean((predicted - test.features[:, 0])[known] ** 2)))
    return float(np.mean(errors))


def test_kmeans_grounding_spreads_samples_more_evenly_than_a_uniform_grid():
    """The paper's claim (section 3), measured on 530-transition data sets like the paper's 504.

    Under the probing exploration the ball spends most revolutions near rest and in high orbit,
    so equal-width H̄ cells get very uneven counts. Over five data sets the coefficient of
    variation of the per-state start counts is ~0.5 for k-means and ~0.8 for the grid, k-means
    leaves fewer (state, action) pairs with < 5 samples (2–3 vs 4–6), and the model predicts
    the next H̄ of 3,180 held-out transitions slightly better (RMSE ~1.21 vs ~1.25 px): a modest
    but consistent gain in precision, as the paper argues.
    """
    spreads, sparse_pairs, rmse = [], [], []
    for data_set in range(5):
        train = paper_like_transitions([probing_run(range(1, 11))] * 2, random_state=data_set)
        test = paper_like_transitions([probing_run(range(1, 11))] * 6, random_state=100 + data_set)
        row = []
        for method in ("kmeans", "uniform"):
            model = fit_model(train, 1.0, method=method, min_count=1)
            per_pair = model.seed_models[0].estimate.counts.sum(axis=2)
            per_state = per_pair.sum(axis=0)
            row.append(
                (
                    per_state.std() / per_state.mean(),
                    (per_pair < 5).sum(),
                    held_out_rmse(model, test),
                )
            )
        (kmeans_spread, kmeans_sparse, kmeans_rmse), (grid_spread, grid_sparse, grid_rmse) = row
        spreads.append(kmeans_spread < grid_spread)
        sparse_pairs.append(kmeans_sparse <= grid_sparse)
        rmse.append((kmeans_rmse, grid_rmse))
    assert all(spreads)
    assert all(sparse_pairs)
    kmeans_rmse, grid_rmse = np.mean(rmse, axis=0)
    assert kmeans_rmse < grid_rmse


class Recorded:
    """A Progress that keeps what it was told."""

    def __init__(self) -> None:
        self.phases: list[tuple[str, int]] = []
        self.stages: list[str | None] = []

    def start(self, phase: str, total: int) -> None:
        self.phases.append((phase, total))

    def advance(self, steps: int = 1, stage: str | None = None) -> None:
        self.stages.append(stage)


def test_a_fit_reports_grounding_estimation_and_solution_of_each_seed(paper_like):
    """In one dimension k-means is exact: the second seed's model is the first's, said so."""
    progress = Recorded()
    model = fit_model(paper_like, 1.0, seeds=(3, 7), progress=progress)
    assert progress.phases == [("fit", 6)]
    assert progress.stages == [
        "seed 3: grounded 10 states",
        "seed 3: estimated the MDP",
        "seed 3: solved by policy iteration",
        "seed 7: the states of seed 3 (exact k-means in one dimension)",
    ]
    first, second = model.seed_models
    assert (first.seed, second.seed, second.grounding.seed) == (3, 7, 7)
    np.testing.assert_array_equal(first.grounding.centers, second.grounding.centers)
    assert first.solution.gain == second.solution.gain


def test_a_fit_in_more_dimensions_grounds_each_seed_itself():
    rng = np.random.default_rng(4)
    actions = rng.integers(0, 2, 400)
    data = paper_like_transitions([actions], random_state=4)
    two = np.column_stack([data.start[:, 0], rng.normal(0.0, 1.0, len(data))])
    after = np.column_stack([data.features[:, 0], rng.normal(0.0, 1.0, len(data))])
    data = dataclasses.replace(data, start=two, features=after)
    progress = Recorded()
    fit_model(data, 1.0, 6, seeds=(0, 1), progress=progress, features=("h_bar", "h_std"))
    assert progress.stages[3] == "seed 1: grounded 6 states"


def test_theta_is_the_mean_over_all_seeds_only_when_every_seed_is_a_threshold():
    assert mean_theta([Threshold(26.0, True), Threshold(28.0, True)]) == 27.0
    assert mean_theta([Threshold(26.0, True), Threshold(math.inf, True)]) == math.inf
    assert math.isnan(mean_theta([Threshold(26.0, True), Threshold(math.nan, False)]))


def test_a_model_without_a_single_threshold_runs_its_first_seeds_state_table(paper_like):
    model = fit_model(paper_like, 1.0, seeds=(0, 1))
    assert isinstance(model.policy(), ThresholdPolicy)
    undecided = FittedModel.from_dict(model.to_dict() | {"theta": None})
    policy = undecided.policy()
    assert isinstance(policy, TablePolicy)
    first = model.seed_models[0]
    for center, action in zip(first.grounding.centers, first.solution.policy, strict=True):
        if action >= 0:
            assert policy.decide(center) == action
    assert undecided.state_of(first.grounding.centers[2]) == 2


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"n_states": 100}, "n_states"),  # more states than distinct start states
        ({"n_states": MAX_STATES + 1}, "n_states"),
        ({"n_states": 100, "seeds": tuple(range(11))}, "seeds"),
        ({"method": "spectral"}, "method"),
        ({"rest_features": np.array([3.0, 1.0])}, "rest_features"),
    ],
)
def test_a_refused_fit_names_its_input_and_survives_a_process_boundary(kwargs, field):
    few = paper_like_transitions([probing_run(range(1, 3))], random_state=0)  # 29 transitions
    with pytest.raises(FitInputError) as refused:
        fit_model(few, 1.0, **kwargs)
    assert refused.value.field == field
    again = pickle.loads(pickle.dumps(refused.value))
    assert (again.field, str(again)) == (field, str(refused.value))


def _with_prev_action(transitions: TransitionSet) -> TransitionSet:
    """The paper-like data with prev_action as a second column (the action each row's start
    revolution ran; a0 at rest)."""
    previous = np.where(transitions.index == 0, 0, np.roll(transitions.action, 1))
    return TransitionSet(
        start=np.column_stack([transitions.start[:, 0], previous]),
        action=transitions.action,
        features=np.column_stack([transitions.features[:, 0], transitions.action]),
        cost=transitions.cost,
        run=transitions.run,
        index=transitions.index,
        valid=transitions.valid,
    )


def test_a_fit_on_more_than_h_bar_is_a_table_not_a_threshold(paper_like):
    data = _with_prev_action(paper_like)
    features = ("h_bar", "prev_action")
    for method in ("kmeans", "product"):
        model = fit_model(data, 1.0, 8, method, seeds=(0, 1), features=features)
        assert model.features == features and not model.is_threshold
        assert [seed.seed for seed in model.seed_models] == [0, 1]
        assert all(not seed.threshold.is_threshold for seed in model.seed_models)
        policy = model.policy()
        assert policy.features == features
        assert policy.grounding.mean is not None
        assert model.policy_r_hat == model.seed_models[0].solution.gain
        again = FittedModel.from_dict(json.loads(json.dumps(model.to_dict())))
        assert again.features == features
        points = np.column_stack([np.linspace(0, 30, 31), np.tile([0.0, 1.0], 16)[:31]])
        assert [policy.decide(p) for p in points] == [again.policy().decide(p) for p in points]
    product = fit_model(data, 1.0, 8, "product", seeds=(0,), features=features)
    assert product.seed_models[0].grounding.centers[:, 1].tolist() == [0.0, 1.0] * 4
    with pytest.raises(ValueError, match="h_bar first"):
        fit_model(data, 1.0, features=("prev_action", "h_bar"))
    with pytest.raises(ValueError, match="prev_action"):
        fit_model(paper_like, 1.0, 4, "product")


def test_models_stored_before_the_richer_features_still_load(paper_like):
    document = fit_model(paper_like, 1.0, 4, seeds=(0,)).to_dict()
    del document["features"]
    for seed in document["seed_models"]:
        del seed["mean"], seed["scale"], seed["exact_column"]
    old = FittedModel.from_dict(document)
    assert old.features == ("h_bar",) and old.seed_models[0].grounding.mean is None
    assert old.policy().decide(np.array([5.0])) == 1
