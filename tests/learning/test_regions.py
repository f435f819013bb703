"""A seed's policy over a grid of two feature columns: the regions the Data view colours."""

import numpy as np
import pytest

from app.control.schedules import probing_run
from app.learning.fit import fit_model
from app.learning.regions import policy_regions
from app.learning.synthetic import paper_like_transitions
from app.learning.transitions import TransitionSet


@pytest.fixture(scope="module")
def with_spread() -> TransitionSet:
    """Paper-like H̄ with a second column (a noisy spread of H) and the previous action."""
    data = paper_like_transitions([probing_run(range(1, 9))] * 3, random_state=1)
    rng = np.random.default_rng(2)
    previous = np.where(data.index == 0, 0, np.roll(data.action, 1))
    spread = rng.uniform(0.0, 4.0, data.start.shape[0])
    return TransitionSet(
        start=np.column_stack([data.start[:, 0], spread, previous]),
        action=data.action,
        features=np.column_stack([data.features[:, 0], np.roll(spread, -1), data.action]),
        cost=data.cost,
        run=data.run,
        index=data.index,
        valid=data.valid,
    )


FEATURES = ("h_bar", "h_std", "prev_action")


def test_each_cell_takes_the_action_the_table_policy_takes_there(with_spread):
    seed = fit_model(with_spread, 1.0, 6, seeds=(0,), features=FEATURES).seed_models[0]
    regions = policy_regions(seed, FEATURES, "h_bar", "h_std", (0.0, 40.0), (0.0, 4.0), 20, 8)
    assert regions.x.shape == (20,) and regions.y.shape == (8,)
    assert regions.x[0] == pytest.approx(1.0) and regions.y[-1] == pytest.approx(3.75)
    assert regions.states.shape == regions.actions.shape == (8, 20)
    held = regions.held["prev_action"]
    assert held == round(seed.grounding.mean[2])
    policy = seed.table_policy(FEATURES)
    for j, y in enumerate(regions.y):
        for i, x in enumerate(regions.x):
            point = np.array([x, y, held])
            assert regions.actions[j, i] == policy.decide(point)
            assert regions.states[j, i] == seed.grounding.assign(point[None, :])[0]
    assert len(np.unique(regions.states)) > 1


def test_a_column_the_policy_does_not_read_changes_nothing_along_it():
    h_bar_only = paper_like_transitions([probing_run(range(1, 9))] * 3, random_state=1)
    seed = fit_model(h_bar_only, 1.0, 5, seeds=(0,)).seed_models[0]
    regions = policy_regions(seed, ("h_bar",), "h_bar", "h_slope", (0.0, 40.0), (-1, 1), 30, 5)
    assert regions.reads == ("h_bar",) and regions.held == {}
    assert (regions.states == regions.states[0]).all()
    assert set(np.unique(regions.actions)) == {0, 1}  # a1 low, a0 on the orbit at α = 1


def test_columns_besides_x_and_y_are_held_at_the_scaler_mean(with_spread):
    seed = fit_model(with_spread, 1.0, 6, seeds=(0,), features=FEATURES).seed_models[0]
    regions = policy_regions(seed, FEATURES, "h_bar", "prev_action", (0, 40), (0, 1), 4, 2)
    assert regions.held == {"h_std": pytest.approx(seed.grounding.mean[1])}


def test_a_grid_needs_ranges_and_cells(with_spread):
    seed = fit_model(with_spread, 1.0, 4, seeds=(0,), features=FEATURES).seed_models[0]
    with pytest.raises(ValueError, match="low < high"):
        policy_regions(seed, ("h_bar",), "h_bar", "h_std", (5.0, 5.0), (0, 1), 4, 4)
    with pytest.raises(ValueError, match="nx, ny"):
        policy_regions(seed, ("h_bar",), "h_bar", "h_std", (0, 5), (0, 1), 0, 4)
    biggest = np.finfo(float).max
    for y_range in ((0.0, biggest), (-biggest, biggest)):
        with pytest.raises(ValueError, match="overflows"):
            policy_regions(seed, ("h_bar",), "h_bar", "h_std", (0, 5), y_range, 4, 60)


def test_the_uniform_grid_reads_h_bar_alone_whatever_the_features(with_spread):
    seed = fit_model(with_spread, 1.0, 5, "uniform", features=FEATURES).seed_models[0]
    regions = policy_regions(seed, FEATURES, "h_bar", "h_std", (0.0, 40.0), (0.0, 4.0), 30, 5)
    assert regions.reads == ("h_bar",) and regions.held == {}
    assert (regions.states == regions.states[0]).all()
