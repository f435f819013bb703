"""The learner axis of `gyre study`: snapshots of one learning run, and the 3 % table."""

import math

import numpy as np
import pytest

from app.experiments.learner_settings import LearnerSettings, TileSettings
from app.experiments.model_free_runs import epsilon_greedy_trajectory, learn_with_snapshots
from app.experiments.study import run_study
from app.experiments.study_curves_report import experience_to_within, within_markdown
from app.experiments.study_grid import load_grid

# A snapshot grid at smoke-test size, its α and sweeps to follow.
SMALL = """
seeds = 2
k_max = 2
revolutions = 30
fit_seeds = 1
n_states = 4
budget = 120
oracle_thresholds = [26.0, 27.5]
snapshots = [60, 120]
"""
TINY = (
    "alphas = [1.0]\n"
    + SMALL
    + """
[[sweeps]]
name = "model-based and tabular Q"
learner = ["model_based", "q_learning"]
"""
)


def studied(tmp_path, text: str):
    """A grid file's grid, and the rows of its study on both cores."""
    path = tmp_path / "grid.toml"
    path.write_text(text)
    grid = load_grid(path)
    return grid, run_study(grid, tmp_path / "study", jobs=2)


def cell(experience: int, r_bar: float, best: float = 20.0) -> dict:
    return {"budget": experience, "r_bar": r_bar, "best_r_bar": best, "regret": best - r_bar}


def test_the_experience_to_within_3_percent_is_where_the_curve_stays_within():
    points = {
        100: [cell(100, 15.0), cell(100, 16.0)],
        300: [cell(300, 19.8), cell(300, 19.6)],  # within, but it leaves again
        1000: [cell(1000, 18.0), cell(1000, 18.5)],
        3000: [cell(3000, 19.5), cell(3000, 19.9)],  # 1.5 % below on average
        10000: [cell(10000, 20.2), cell(10000, 19.0)],  # 2 % below
    }
    assert experience_to_within(points) == 3000
    assert experience_to_within({100: [cell(100, 10.0)], 300: [cell(300, 19.0)]}) is None
    assert experience_to_within(points, tolerance=0.25) == 100


def test_the_3_percent_table_gives_the_median_and_the_seeds_within_beside_the_mean():
    line = {"learner": "ppo", "features": "h_bar+h_std", "grounding": "kmeans", "n_states": 10}
    line |= {"exploration": "probing", "alpha": 2.0}
    rows = [line | cell(10_000, r) for r in (19.9, 19.5, 19.8, 10.0, 19.9)]
    (row,) = within_markdown(rows, [2.0]).splitlines()[2:]
    assert row == "| ppo (h_bar+h_std) | 2 | 5 | not within 10,000 | — | +10.9% | +1.0% | 4/5 |"


def frozen(learner: str, snapshots: list[int]) -> list:
    return learn_with_snapshots(learner, ("h_bar", "h_std"), "kmeans", 4, 1.0, 3, snapshots, 2)


def test_the_tile_coders_settings_reach_its_learner():
    settings = LearnerSettings(tile_q=TileSettings(tiles_per_dim=3, n_tilings=2, step_size=0.1))
    ((_, policy),) = learn_with_snapshots(
        "tile_q", ("h_bar",), "kmeans", 4, 1.0, 0, [5], 2, settings
    )
    assert (policy.coder.tiles_per_dim, policy.coder.n_tilings) == (3, 2)
    assert policy.weights.shape == (2, 2 * (3 + 1))


@pytest.mark.slow
@pytest.mark.parametrize("learner", ["q_learning", "tile_q"])
def test_a_snapshot_is_the_policy_of_a_run_stopped_there(learner):
    (early, short), (late, later) = frozen(learner, [40, 120])
    ((alone, stopped),) = frozen(learner, [40])
    assert (early, late, alone) == (40, 120, 40)
    if learner == "q_learning":
        np.testing.assert_array_equal(short.actions, stopped.actions)
        np.testing.assert_array_equal(short.grounding.centers, stopped.grounding.centers)
    else:
        np.testing.assert_array_equal(short.weights, stopped.weights)
        assert not np.array_equal(short.weights, later.weights)  # learning went on after it
    point = np.array([25.0, 1.0])
    assert short.decide(point) == stopped.decide(point) in (0, 1)


@pytest.mark.slow
def test_a_snapshot_grid_gives_every_learner_a_point_per_snapshot(tmp_path):
    grid, rows = studied(tmp_path, TINY)
    assert len(rows) == 2 * 2 * 2  # two learners × two snapshots × two seeds
    learners = ("model_based", "q_learning")
    assert {(r["learner"], r["budget"]) for r in rows} == {
        (learner, experience) for learner in learners for experience in (60, 120)
    }
    for row in rows:
        assert row["regret"] == pytest.approx(row["best_r_bar"] - row["r_bar"])
        assert math.isnan(row["r_hat"]) == (row["learner"] == "q_learning")
    table = within_markdown(rows, grid.alphas)
    assert table.count("\n") == 2 + 2  # header, rule, one line per learner
    assert "q_learning (h_bar, kmeans, N_s=4) | 1 | 2 |" in table


BATCH = (
    "alphas = [1.0, 2.0]\n"
    + SMALL
    + """
[[sweeps]]
name = "fitted Q on the probing schedule's data"
learner = ["fitted_q"]

[[sweeps]]
name = "the model-based learner on the tabular Q-learner's experience"
exploration = ["epsilon_greedy"]
"""
)


@pytest.mark.slow
def test_the_q_learners_experience_repeats_grows_by_prefix_and_starts_at_rest():
    long = epsilon_greedy_trajectory(("h_bar",), "kmeans", 4, 1.0, 3, 120, 2).transitions
    short = epsilon_greedy_trajectory(("h_bar",), "kmeans", 4, 1.0, 3, 120, 2).transitions(60)
    np.testing.assert_array_equal(long(60).action, short.action)
    np.testing.assert_array_equal(long(60).features, short.features)
    first = long(120)
    assert len(first) == 120 and set(np.unique(first.action)) <= {0, 1}
    within = first.run[1:] == first.run[:-1]  # each row's successor starts the next row
    np.testing.assert_array_equal(first.features[:-1][within], first.start[1:][within])
    assert first.start[0, 0] < 10.0  # from rest


@pytest.mark.slow
def test_batch_learners_learn_from_the_probing_data_or_the_q_learners_experience(tmp_path):
    grid, rows = studied(tmp_path, BATCH)
    lines = {(r["learner"], r["exploration"]) for r in rows}
    assert lines == {("fitted_q", "probing"), ("model_based", "epsilon_greedy")}
    assert len(rows) == 2 * 2 * 2 * 2  # two learners × two snapshots × two α × two seeds
    for row in rows:
        assert math.isnan(row["r_hat"]) == (row["learner"] == "fitted_q")
        assert np.isfinite(row["r_bar"]) and row["regret"] == pytest.approx(
            row["best_r_bar"] - row["r_bar"]
        )
    table = within_markdown(rows, grid.alphas)
    assert "fitted_q (h_bar, probing) | 1 |" in table
    assert "model_based (h_bar, kmeans, N_s=4, epsilon_greedy) | 2 |" in table
