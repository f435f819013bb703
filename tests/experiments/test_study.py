"""`gyre study`: the grid, the comparison with the best threshold, resuming, Dask = local."""

import json
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pyarrow.csv
import pyarrow.parquet
import pytest

from app.experiments.study import LearnerTask, compare_with_oracle, run_study, tasks_of
from app.experiments.study_grid import EXPLORATIONS, Config, GridError, load_grid
from app.experiments.study_report import mean_ci, summary_markdown

TINY = """
alphas = [1.0, 2.0]
seeds = 2
k_max = 2
revolutions = 30
fit_seeds = 1
n_states = 4
budget = 1
oracle_thresholds = [26.0, 27.5]

[[sweeps]]
name = "two learners"
features = [["h_bar"], ["h_bar", "prev_action"]]
grounding = ["kmeans"]
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "grid.toml"
    path.write_text(text)
    return path


def test_sweeps_cross_their_axes_and_share_the_defaults(tmp_path):
    grid = load_grid(Path("examples/study-default.toml"))
    configs = grid.configs()
    assert len(configs) == len(set(configs))  # the sweeps' common cell is run once
    assert Config(("h_bar",), "kmeans", 10, 2) in configs
    assert Config(("h_bar", "prev_action"), "product", 14, 2) in configs
    assert Config(("h_bar",), "kmeans", 10, 4) in configs
    assert {c.grounding for c in configs if c.n_states == 14} == {"kmeans", "uniform", "product"}
    assert grid.thresholds[-1] == math.inf and grid.seeds >= 10
    quick = load_grid(Path("examples/study-default.toml"), quick=True)
    assert quick.seeds == 2 and max(c.n_states for c in quick.configs()) <= 6


@pytest.mark.parametrize(
    "text, key",
    [
        ("seeds = 0\n[[sweeps]]\nname = 'x'\n", "seeds"),
        ("[[sweeps]]\nname = 'x'\nfeatures = [['h_bar', 'speed']]\n", "speed"),
        ("[[sweeps]]\nname = 'x'\ngrounding = ['pca']\n", "grounding"),
        ("alpha = [1]\n[[sweeps]]\nname = 'x'\n", "alpha"),
        ("[[sweeps]\n", "grid.toml"),
    ],
)
def test_a_bad_grid_names_the_key(tmp_path, text, key):
    with pytest.raises(GridError, match=key):
        load_grid(write(tmp_path, text))


def test_each_cell_meets_the_best_threshold_of_its_alpha_and_seed():
    oracle = [
        {"seed": 0, "theta": 26.0, "h_bar": 25.0, "c_bar": 2.0},
        {"seed": 0, "theta": math.inf, "h_bar": 28.0, "c_bar": 5.0},
        {"seed": 1, "theta": 26.0, "h_bar": 20.0, "c_bar": 1.0},
    ]
    cell = {"seed": 0, "r_hat": 24.0, "r_bar": 25.0}
    cheap, dear, other = compare_with_oracle(
        [cell | {"alpha": 0.5}, cell | {"alpha": 2.0}, cell | {"alpha": 2.0, "seed": 1}], oracle
    )
    assert (cheap["best_theta"], cheap["best_r_bar"]) == (math.inf, 25.5)
    assert cheap["regret"] == pytest.approx(0.5)
    assert (dear["best_theta"], dear["best_r_bar"], dear["regret"]) == (26.0, 21.0, -4.0)
    assert other["best_r_bar"] == 18.0
    assert cheap["r_hat_error"] == pytest.approx(1.0 / 25.0)


def test_a_bimodal_learner_shows_its_median_and_how_many_seeds_came_within_3_percent():
    """Two seeds near the best threshold and one that never lifts the ball: the mean alone
    would read as a learner 30 % short everywhere."""
    config = {"learner": "q_learning", "features": "h_bar", "grounding": "kmeans"}
    config |= {"n_states": 10, "exploration": "probing", "budget": 1000, "alpha": 1.0}
    cells = [
        config
        | {"seed": s, "r_bar": r, "h_bar": r, "c_bar": 0.0, "r_hat_error": math.nan}
        | {"regret": 24.5 - r, "best_r_bar": 24.5, "is_threshold": False}
        for s, r in enumerate([24.4, 24.0, 3.0])
    ]
    (line,) = [row for row in summary_markdown(cells, "gyre study").splitlines() if "q_lea" in row]
    assert line.endswith("| 24.000 | 2/3 | 0/3 |") and "| on-line |" in line


def test_mean_ci_covers_the_mean_of_its_seeds():
    mean, low, high = mean_ci([20.0, 21.0, 22.0, 23.0, 24.0, 20.5, 22.5, 21.5, 23.5, 22.0])
    assert mean == pytest.approx(22.0)
    assert low < mean < high and high - low < 2.5
    assert math.isnan(mean_ci([1.0, 2.0])[1])


@pytest.mark.slow
def test_a_study_writes_its_outputs_and_resumes_where_it_stopped(tmp_path):
    grid = load_grid(write(tmp_path, TINY))
    out = tmp_path / "study"
    rows = run_study(grid, out, jobs=2)
    assert len(rows) == 2 * 2 * 2  # two learners × two α × two seeds
    assert {r["features"] for r in rows} == {"h_bar", "h_bar+prev_action"}
    for row in rows:
        assert row["regret"] == pytest.approx(row["best_r_bar"] - row["r_bar"])
        assert row["best_theta"] in (26.0, 27.5, math.inf)
    tasks = sorted((out / "tasks").glob("*.json"))
    assert len(tasks) == 2 * 3 + 2 * 2  # the oracle's 3 thresholds per seed, then the cells
    lost, kept = tasks[0], tasks[1:]
    stamps = {path: path.stat().st_mtime_ns for path in kept}
    lost.unlink()  # a study killed before this task finished
    finished = run_study(grid, out, finished_only=True)
    assert not lost.exists()
    assert len(finished) == 4 and len({r["features"] for r in finished}) == 1
    again = run_study(grid, out, jobs=1)
    assert lost.exists()
    assert all(path.stat().st_mtime_ns == stamp for path, stamp in stamps.items())
    assert [without_time(r) for r in again] == [without_time(r) for r in rows]
    assert "| h_bar | kmeans | 4 | probing | 1 | 2 | 2 |" in summary_markdown(again, "gyre study")
    with pytest.raises(ValueError, match="another grid"):
        run_study(grid.model_copy(update={"seeds": 3}), out)


def without_time(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in ("seconds", "cpu_seconds")}


@pytest.mark.slow
def test_a_dask_cluster_gives_the_local_results(tmp_path):
    from distributed import LocalCluster

    grid = load_grid(write(tmp_path, TINY))
    local = run_study(grid, tmp_path / "local", jobs=2)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True) as cluster:
        remote = run_study(grid, tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert [without_time(r) for r in remote] == [without_time(r) for r in local]


@pytest.mark.slow
def test_the_quick_study_from_the_command_line(tmp_path):
    out = tmp_path / "quick"
    command = [sys.executable, "-m", "app.cli", "study", "--grid", "examples/study-default.toml"]
    subprocess.run([*command, "--out", str(out), "--quick"], check=True, capture_output=True)
    table = pyarrow.parquet.read_table(out / "cells.parquet")
    assert table.num_rows == len(load_grid(Path("examples/study-default.toml"), True).configs()) * 4
    assert {"r_bar", "h_bar", "c_bar", "r_hat_error", "regret"} <= set(table.column_names)
    assert (out / "cells.csv").read_text().count("\n") == table.num_rows + 1
    assert {"exploration", "cpu_seconds", "explored_h_bar"} <= set(table.column_names)
    thresholds = pyarrow.csv.read_csv(out / "oracle.csv")
    assert thresholds.num_rows == 2 * 4 and {"theta", "h_bar", "c_bar"} <= set(
        thresholds.column_names
    )
    summary = (out / "summary.md").read_text()
    assert "--quick" in summary and "| h_bar+prev_action | product |" in summary
    assert json.loads((out / "settings.json").read_text())["seeds"] == 2
    for figure in ("fig_r_bar_vs_alpha.png", "fig_learning_curve.png"):
        assert (out / figure).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_exploration_is_an_axis_and_part_of_each_cells_key():
    grid = load_grid(Path("examples/study-default.toml"))
    schemes = {}
    for config in grid.configs():
        schemes.setdefault((config.features, config.budget), set()).add(config.exploration)
    for features in (("h_bar",), ("h_bar", "phase"), ("h_bar", "h_std"), ("h_bar", "prev_action")):
        assert schemes[(features, 2)] == {"probing", "random", "optimistic"}, features
    assert schemes[(("h_bar",), 1)] == schemes[(("h_bar",), 4)] == schemes[(("h_bar",), 2)]
    probing = Config(("h_bar",), "kmeans", 10, 2)
    keys = {LearnerTask(replace(probing, exploration=e), 0).key for e in EXPLORATIONS}
    assert len(keys) == len(EXPLORATIONS)  # cached cells of one scheme are never another's


@pytest.mark.parametrize(
    "text, key",
    [
        ("[[sweeps]]\nname = 'x'\nexploration = ['greedy']\n", "exploration"),
        (
            "snapshots = [100]\nbudget = 100\n[[sweeps]]\nname = 'x'\nlearner = ['tile_q']\n"
            "exploration = ['random']\n",
            "exploration",
        ),
        ("learner = 'q_learning'\n[[sweeps]]\nname = 'x'\n", "snapshots"),
        ("budget = 100\n[[sweeps]]\nname = 'x'\n", "probing runs"),
        ("snapshots = [100, 1000]\nbudget = 50\n[[sweeps]]\nname = 'x'\n", "budget"),
        ("snapshots = [0]\nbudget = 50\n[[sweeps]]\nname = 'x'\n", "snapshots"),
        ("[[sweeps]]\nname = 'x'\nlearner = ['dqn']\n", "learner"),
        ("[[sweeps]]\nname = 'x'\nlearner = ['fitted_q']\n", "snapshots"),
        ("[[sweeps]]\nname = 'x'\nexploration = ['epsilon_greedy']\n", "snapshots"),
    ],
)
def test_a_bad_learner_axis_names_the_key(tmp_path, text, key):
    with pytest.raises(GridError, match=key):
        load_grid(write(tmp_path, text))


SETTINGS_GRID = """
snapshots = [100]
budget = 100
[[sweeps]]
name = "every learner"
learner = ["model_based", "q_learning", "tile_q"]
[[sweeps]]
name = "the model-based learner on the Q-learner's experience"
exploration = ["epsilon_greedy"]
"""


def keys(grid) -> dict[tuple[str, str], set[str]]:
    found: dict[tuple[str, str], set[str]] = {}
    for task in tasks_of(grid):
        if hasattr(task, "config"):
            found.setdefault((task.config.learner, task.config.exploration), set()).add(task.key)
    return found


def test_a_learners_settings_are_part_of_its_cells_and_of_no_other_learners(tmp_path):
    untuned = keys(load_grid(write(tmp_path, SETTINGS_GRID)))
    tuned = load_grid(
        write(tmp_path, SETTINGS_GRID + "[settings.q_learning]\nstep_size = 0.3\nepsilon = 0.2\n")
    )
    assert tuned.settings.q_learning.step_size == 0.3
    changed = {line for line, cells in keys(tuned).items() if cells != untuned[line]}
    # epsilon = 0.2 is the default: only the step size counts, where the Q-learner acts.
    assert changed == {("q_learning", "probing"), ("model_based", "epsilon_greedy")}


@pytest.mark.parametrize(
    "table, key",
    [
        ("[settings.q_learning]\nstep = 0.3\n", "step"),
        ("[settings.ppo]\ngamma = 1.0\n", "gamma"),
        ("[settings.dqn]\nlr = 1\n", "dqn"),
    ],
)
def test_a_bad_setting_names_its_key(tmp_path, table, key):
    with pytest.raises(GridError, match=key):
        load_grid(write(tmp_path, SETTINGS_GRID + table))


def test_a_snapshot_grid_evaluates_each_learner_up_to_its_own_budget(tmp_path):
    grid = load_grid(Path("examples/study-sample-efficiency.toml"))
    learners = {c.learner for c in grid.configs()}
    assert learners == {"model_based", "fitted_q", "q_learning", "tile_q", "ppo"}
    assert grid.seeds >= 10 and grid.snapshots[0] == 100
    batch = {(c.learner, c.exploration) for c in grid.configs() if c.features == ("h_bar",)}
    assert {("fitted_q", "probing"), ("model_based", "epsilon_greedy")} <= batch
    fitted_q_data = {e for learner, e in batch if learner == "fitted_q"}
    assert fitted_q_data <= {e for learner, e in batch if learner == "model_based"}
    assert max(c.budget for c in grid.configs() if c.learner == "ppo") == 100_000
    capped = load_grid(
        write(tmp_path, "snapshots = [100, 300, 1000]\nbudget = 300\n[[sweeps]]\nname = 'x'\n")
    )
    (config,) = capped.configs()
    assert capped.snapshots_of(config) == [100, 300]
