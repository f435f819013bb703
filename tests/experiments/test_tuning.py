"""`gyre tune`: trials on seeds the study does not report, resumable, the best as a grid table;
the shipped sample-efficiency grid runs with them, and its committed tasks are of that grid."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pyarrow.csv
import pytest

from app.experiments import tuning
from app.experiments.learner_settings import UNTUNED
from app.experiments.study import run_study, tasks_of
from app.experiments.study_grid import load_grid
from app.experiments.tuning import TuningError, search_of, settings_toml, tune

TINY = """
alphas = [1.0, 2.0]
seeds = 3
k_max = 2
revolutions = 20
fit_seeds = 1
n_states = 4
budget = 60
oracle_thresholds = [26.0]
snapshots = [30, 60]

[[sweeps]]
name = "tabular Q and fitted Q"
learner = ["q_learning", "fitted_q"]
"""


@pytest.fixture
def grid(tmp_path: Path):
    path = tmp_path / "grid.toml"
    path.write_text(TINY)
    return load_grid(path)


@pytest.mark.parametrize(
    "field, kwargs",
    [
        ("seeds", {"learner": "q_learning", "seeds": (2, 900)}),
        ("learner", {"learner": "ppo"}),  # none in the grid
        ("learner", {"learner": "model_based"}),  # nothing to tune: N_s is the grid's
        ("budget", {"learner": "q_learning", "budget": 10}),
    ],
)
def test_a_search_that_would_tune_on_reported_seeds_or_nothing_is_refused(grid, field, kwargs):
    with pytest.raises(TuningError) as refused:
        search_of(grid, **kwargs)
    assert refused.value.field == field


@pytest.mark.slow
def test_a_search_keeps_its_trials_resumes_and_its_best_reads_back_as_grid_settings(grid, tmp_path):
    search = search_of(grid, "q_learning", seeds=(900,), budget=30)
    first = tune(search, 2, tmp_path / "tuning", jobs=1)
    assert json.loads((tmp_path / "tuning" / "q_learning.json").read_text()) == first
    again = tune(search, 3, tmp_path / "tuning", jobs=1)  # one more trial, the first two kept
    assert [t["number"] for t in first["trials"]] == [0, 1]
    assert [t["settings"] for t in again["trials"][:2]] == [t["settings"] for t in first["trials"]]
    scores = [t["score"] for t in again["trials"]] + [again["untuned"]["score"]]
    assert len(again["trials"]) == 3 and again["best"]["score"] == max(scores)
    assert again["snapshots"] == [30] and again["seeds"] == [900]
    assert json.loads((tmp_path / "tuning" / "q_learning.json").read_text()) == again
    untuned = tuning.trial_rows(search, {}, 1)  # the defaults, scored as a trial is
    assert (
        first["untuned"]
        == again["untuned"]
        == {
            "settings": UNTUNED.q_learning.model_dump(),
            "score": pytest.approx(np.mean([r["r_bar"] for r in untuned])),
            "cpu_seconds": pytest.approx(first["untuned"]["cpu_seconds"]),
        }
    )
    table = tomllib.loads(settings_toml(again))["settings"]["q_learning"]
    tuned = load_grid(_with(tmp_path, settings_toml(again)))
    assert tuned.settings.q_learning.model_dump() == pytest.approx(
        tuned.settings.q_learning.model_copy(update=table).model_dump(), rel=1e-5
    )


def test_where_no_trial_beats_the_defaults_the_defaults_are_the_best(grid, tmp_path, monkeypatch):
    """A search whose trials all score below the learner's defaults gives the defaults."""
    search = search_of(grid, "q_learning", seeds=(900,), budget=30)

    def scored(_search, settings, _jobs):
        return [{"r_bar": 20.0 if settings else 21.0, "cpu_seconds": 1.0}]

    monkeypatch.setattr(tuning, "trial_rows", scored)
    result = tune(search, 2, tmp_path / "tuning", jobs=1)
    assert result["best"] == {
        "settings": UNTUNED.q_learning.model_dump(),
        "score": 21.0,
        "trial": None,
    }
    assert tomllib.loads(settings_toml(result))["settings"]["q_learning"] == pytest.approx(
        UNTUNED.q_learning.model_dump()
    )


def _with(tmp_path: Path, table: str) -> Path:
    path = tmp_path / "tuned.toml"
    path.write_text(TINY + table)
    return path


def gyre_tune(grid: Path, *options: str) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "app.cli", "tune", "--grid", str(grid), *options]
    return subprocess.run(command, capture_output=True, text=True, check=False)


@pytest.mark.slow
def test_gyre_tune_runs_fitted_q_and_prints_its_table(tmp_path):
    path = tmp_path / "grid.toml"
    path.write_text(TINY)
    out = str(tmp_path / "t")
    done = gyre_tune(
        path,
        "--learner",
        "fitted_q",
        "--trials",
        "1",
        "--budget",
        "30",
        "--seeds",
        "900",
        "--out",
        out,
        "-q",
    )
    assert done.returncode == 0, done.stderr
    assert "1 trials of fitted_q" in done.stdout and "[settings.fitted_q]" in done.stdout
    assert "(defaults " in done.stdout
    refused = gyre_tune(path, "--learner", "fitted_q", "--seeds", "1,900", "--out", out)
    assert refused.returncode == 2 and "--seeds" in refused.stderr


@pytest.mark.slow
def test_a_search_cut_short_keeps_what_it_found(grid, tmp_path, monkeypatch):
    search = search_of(grid, "q_learning", seeds=(900,), budget=30)
    real_rows, calls = tuning.trial_rows, []

    def rows_then_fail(*args):
        calls.append(args)
        if len(calls) == 2:
            raise RuntimeError("the machine went down")
        return real_rows(*args)

    monkeypatch.setattr(tuning, "trial_rows", rows_then_fail)
    with pytest.raises(RuntimeError):
        tune(search, 3, tmp_path / "tuning", jobs=1)
    kept = json.loads((tmp_path / "tuning" / "q_learning.json").read_text())
    assert [t["number"] for t in kept["trials"]] == [0] and kept["untuned"] is None


ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "examples/study-sample-efficiency.toml"
TUNED = ROOT / "docs/sample_efficiency/tuning"


def test_the_sample_efficiency_grid_runs_every_learner_with_its_committed_tuning():
    """Each tunable learner of the shipped grid has its search committed, run on that grid's
    configuration and on seeds the grid does not report, and the grid runs the search's best."""
    grid = load_grid(SHIPPED)
    results = {path.stem: json.loads(path.read_text()) for path in TUNED.glob("*.json")}
    assert set(results) == {c.learner for c in grid.configs()} & set(tuning.SPACES)
    for learner, result in results.items():
        assert result["configuration"] == search_of(grid, learner).config.label
        assert not set(result["seeds"]) & set(range(grid.seeds))
        scores = [t["score"] for t in result["trials"]] + [result["untuned"]["score"]]
        assert result["best"]["score"] == max(scores)
        table = tomllib.loads(settings_toml(result))["settings"][learner]
        shipped = getattr(grid.settings, learner)
        assert shipped.model_dump() == pytest.approx(
            shipped.model_copy(update=table).model_dump(), rel=1e-5
        )


STUDIED = ROOT / "docs/sample_efficiency"


def test_the_committed_sample_efficiency_tasks_belong_to_the_shipped_grid():
    """The study's committed cache resumes from a clone: it was written for the grid as shipped
    (an edited grid would refuse it), and each of its files is one of that grid's tasks."""
    grid = load_grid(SHIPPED)
    assert json.loads((STUDIED / "grid.json").read_text()) == grid.model_dump(mode="json")
    keys = {task.key for task in tasks_of(grid)}
    committed = {path.stem for path in (STUDIED / "tasks").glob("*.json")}
    assert committed and committed <= keys


def test_the_committed_sample_efficiency_cells_are_what_its_committed_tasks_give(tmp_path: Path):
    """cells.csv, which the docs' numbers are generated from, is what the study reports of the
    committed tasks (`gyre study --finished-only`): neither was edited apart from the other."""
    shutil.copytree(STUDIED / "tasks", tmp_path / "tasks")
    rows = run_study(load_grid(SHIPPED), tmp_path, finished_only=True)
    committed = pyarrow.csv.read_csv(STUDIED / "cells.csv").to_pylist()
    assert len(committed) == len(rows) > 0
    for row, stored in zip(rows, committed, strict=True):
        assert row.keys() == stored.keys()
        for column, value in row.items():
            if isinstance(value, float):  # NaN is stored as an empty field
                read = math.nan if stored[column] is None else stored[column]
                assert read == pytest.approx(value, nan_ok=True), column
            else:
                assert stored[column] == value, column
