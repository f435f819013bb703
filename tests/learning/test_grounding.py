"""Grounding states by k-means (exact in one dimension) and by a uniform H̄ grid."""

import itertools

import numpy as np
import pytest

from app.learning.grounding import Grounding, ground
from app.learning.synthetic import paper_like_transitions


@pytest.fixture
def start() -> np.ndarray:
    rng = np.random.default_rng(1)
    return np.concatenate([rng.normal(5.0, 1.0, 200), rng.normal(27.0, 1.5, 300)])[:, None]


def test_kmeans_centres_are_sorted_and_labels_follow_assign(start):
    grounding = ground(start, n_states=6, seed=3)
    assert grounding.method == "kmeans"
    assert grounding.centers.shape == (6, 1)
    assert np.all(np.diff(grounding.centers[:, 0]) > 0)
    labels = grounding.assign(start)
    assert set(labels.tolist()) == set(range(6))
    members = [start[labels == state, 0] for state in range(6)]
    for state in range(6):
        assert grounding.centers[state, 0] == pytest.approx(members[state].mean(), abs=0.1)
    for lower, upper in itertools.pairwise(members):
        assert lower.max() < upper.min()
    np.testing.assert_array_equal(grounding.assign(start[:, 0]), labels)


def test_kmeans_is_reproducible_per_seed(start):
    first = ground(start, n_states=8, seed=7, n_init=1)
    again = ground(start, n_states=8, seed=7, n_init=1)
    np.testing.assert_array_equal(first.centers, again.centers)


def test_kmeans_uses_every_feature_column():
    start = np.array([[0.0, 0.0], [0.05, 0.0], [0.1, 0.0], [0.0, 10.0], [0.05, 10.0], [0.1, 10.0]])
    grounding = ground(start, n_states=2, seed=0)
    assert grounding.centers.shape == (2, 2)
    labels = grounding.assign(start)
    assert labels[0] == labels[1] == labels[2] != labels[3] == labels[4] == labels[5]


def test_kmeans_standardises_so_a_feature_in_small_units_still_counts():
    """H̄ spread evenly over 20 px, a second feature in two tight groups 0.1 apart: in raw
    units k-means would cut H̄; standardised, it finds the groups. The scaler is kept."""
    rng = np.random.default_rng(0)
    h_bar = rng.uniform(5.0, 25.0, 400)
    group = rng.integers(0, 2, 400)
    start = np.column_stack([h_bar, 0.1 * group + rng.normal(0.0, 0.005, 400)])
    grounding = ground(start, n_states=2, seed=0)
    labels = grounding.assign(start)
    assert abs(np.corrcoef(labels, group)[0, 1]) > 0.99
    np.testing.assert_allclose(grounding.mean, start.mean(axis=0))
    np.testing.assert_allclose(grounding.scale, start.std(axis=0))
    unscaled = Grounding(grounding.centers, "kmeans")  # the same centres without the scaler
    assert abs(np.corrcoef(unscaled.assign(start), group)[0, 1]) < 0.9
    again = Grounding.from_dict(grounding.to_dict())
    np.testing.assert_array_equal(again.assign(start), labels)


def test_product_grounding_pairs_kmeans_states_with_the_previous_action():
    rng = np.random.default_rng(2)
    h_bar = np.concatenate([rng.normal(5.0, 0.5, 100), rng.normal(25.0, 0.5, 100)])
    prev = rng.integers(0, 2, 200).astype(float)
    start = np.column_stack([h_bar, prev])
    grounding = ground(start, n_states=4, method="product", seed=0, exact_column=1)
    assert grounding.method == "product" and grounding.n_states == 4
    np.testing.assert_allclose(grounding.centers[:, 0], [5.0, 5.0, 25.0, 25.0], atol=0.2)
    assert grounding.centers[:, 1].tolist() == [0.0, 1.0, 0.0, 1.0]
    labels = grounding.assign(start)
    np.testing.assert_array_equal(labels, 2 * (h_bar > 15.0) + prev.astype(int))
    # The previous action decides first, however near the other action's centre the H̄ is.
    assert grounding.assign(np.array([[5.0, 1.0]]))[0] == 1
    # A value no state has falls back to the nearest centre over every column.
    only_a1 = grounding.subset(grounding.centers[:, 1] == 1.0)
    assert only_a1.assign(np.array([[24.0, 0.0]]))[0] == 1
    with pytest.raises(ValueError, match="multiple"):
        ground(start, n_states=3, method="product", exact_column=1)
    with pytest.raises(ValueError, match="prev_action"):
        ground(start, n_states=4, method="product")


def test_uniform_grid_splits_the_h_bar_range_evenly(start):
    grounding = ground(np.column_stack([start, start]), n_states=4, method="uniform")
    low, high = start.min(), start.max()
    width = (high - low) / 4
    np.testing.assert_allclose(grounding.centers[:, 0], low + width * (np.arange(4) + 0.5))
    assert grounding.centers.shape == (4, 1)
    assert grounding.assign(np.array([low - 100.0, low + 1.1 * width, high + 5.0])).tolist() == [
        0,
        1,
        3,
    ]


def test_too_many_states_for_the_data_raise():
    with pytest.raises(ValueError, match="3 distinct start states"):
        ground(np.array([1.0, 1.0, 2.0, 3.0]), n_states=4)


@pytest.mark.parametrize(
    "kwargs, match",
    [({"method": "grid"}, "method"), ({"n_states": 0}, "n_states"), ({"n_init": 0}, "n_init")],
)
def test_invalid_arguments_raise(start, kwargs, match):
    with pytest.raises(ValueError, match=match):
        ground(start, **({"n_states": 3} | kwargs))


def test_unsorted_centres_are_rejected():
    with pytest.raises(ValueError, match="sorted"):
        Grounding(np.array([[2.0], [1.0]]), "kmeans")


def within_sum_of_squares(values: np.ndarray, labels: np.ndarray) -> float:
    return float(
        sum(((values[labels == s] - values[labels == s].mean()) ** 2).sum() for s in set(labels))
    )


def test_kmeans_in_one_dimension_is_the_global_optimum_for_every_seed():
    """The states of H̄ alone are, of all ways to cut the sample into N_s intervals, the one with
    the least within-state sum of squares (every way is tried here), whatever the seed."""
    h_bar = np.random.default_rng(5).normal(20.0, 5.0, 14)
    ordered = np.sort(h_bar)
    best = min(
        sum(((part - part.mean()) ** 2).sum() for part in np.split(ordered, list(cuts)))
        for cuts in itertools.combinations(range(1, ordered.size), 3)
    )
    grounding = ground(h_bar, n_states=4, seed=0)
    assert within_sum_of_squares(h_bar, grounding.assign(h_bar)) == pytest.approx(best, rel=1e-12)
    for seed in (1, 2, 3):
        np.testing.assert_array_equal(
            ground(h_bar, n_states=4, seed=seed).centers, grounding.centers
        )


@pytest.mark.parametrize("random_state", range(4))
def test_kmeans_in_one_dimension_is_never_worse_than_lloyds_restarts(random_state):
    """What it replaced: the best of 10 Lloyd runs per seed, whose sum of squares it matches or
    beats on paper-like data."""
    from sklearn.cluster import KMeans

    actions = np.random.default_rng(random_state).integers(0, 2, 600)
    h_bar = paper_like_transitions([actions], random_state=random_state).start[:, 0]
    exact = within_sum_of_squares(h_bar, ground(h_bar, n_states=10).assign(h_bar))
    for seed in range(5):
        lloyd = KMeans(10, n_init=10, random_state=seed).fit(h_bar[:, None])
        assert exact <= lloyd.inertia_ * (1 + 1e-9)
