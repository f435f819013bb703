"""The paper's learning result on the simulated rig (section 4, Table 1 and Figure 3).

One full-size experiment per seed (exploration with the paper's schedule, fits for α = 0, 1, 2,
1000-revolution evaluations, and the threshold sweep); the claims must hold for each seed.
"""

import copy
import itertools
import json
import math
import subprocess
import sys

import pytest

from app.experiments.reproduce import (
    PENDING,
    QUICK,
    ReproduceSettings,
    reproduce,
    run_experiment,
    table1_markdown,
    table1_rows,
)
from app.learning import SeedModel

SEEDS = (0, 1, 2)
# The bounds the README quotes. |R̂ − R̄| / R̄ for every α (the paper's worst was 6.7 %).
PREDICTION_TOLERANCE = 0.05
# How far a learned policy's R̄ may fall below the best fixed threshold's.
ORACLE_TOLERANCE = 0.03
# How much better at a policy's own α another, different policy may score (evaluation noise).
RIVAL_TOLERANCE = 0.01
# θ and R̂ at α = 1 and 2 per rig seed as the 10 Lloyd restarts per k-means seed learned them
# before k-means on H̄ was exact (app.learning.grounding), and how far the exact grounding, the
# optimum those restarts approximate, may move them (px, px per revolution; the README's bound).
RESTARTS = {
    0: (26.9996, 24.5830, 22.0830),
    1: (26.8309, 24.5642, 22.0868),
    2: (27.0100, 24.5600, 22.0600),
}
EXACT_TOLERANCE_PX = 0.02


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> dict[int, dict]:
    tmp = tmp_path_factory.mktemp("reproduce")
    return {seed: reproduce(tmp / f"seed{seed}", seed, ReproduceSettings()) for seed in SEEDS}


def by_alpha(result: dict) -> dict[float, dict]:
    return {row["alpha"]: row for row in result["alphas"]}


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_exact_kmeans_learns_the_thresholds_the_restarts_learned(results, seed):
    rows = by_alpha(results[seed])
    theta, *r_hats = RESTARTS[seed]
    for alpha, r_hat in zip((1.0, 2.0), r_hats, strict=True):
        assert rows[alpha]["theta"] == pytest.approx(theta, abs=EXACT_TOLERANCE_PX)
        assert rows[alpha]["r_hat"] == pytest.approx(r_hat, abs=EXACT_TOLERANCE_PX)


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_the_learned_policies_are_the_papers(results, seed):
    rows = by_alpha(results[seed])
    print(
        json.dumps(
            {
                a: {
                    k: r[k]
                    for k in (
                        "theta",
                        "h_bar",
                        "c_bar",
                        "r_bar",
                        "r_hat",
                        "oracle_theta",
                        "oracle_r_bar",
                    )
                }
                for a, r in rows.items()
            }
        )
    )
    # No cost of control: a1 everywhere.
    assert rows[0.0]["theta"] == "inf" and rows[0.0]["c_bar"] == pytest.approx(5.0)
    # With a cost, a single threshold that falls as the cost rises; height and effort fall too.
    for alpha in (1.0, 2.0):
        assert all(m["is_threshold"] for m in rows[alpha]["models"])
        assert rows[alpha]["theta"] != "inf"
    assert rows[2.0]["theta"] <= rows[1.0]["theta"]
    # Every policy is evaluated on the same disturbances, so an unchanged policy scores the same:
    # θ(2) = θ(1) is allowed (on this rig the best fixed threshold is the same for both), and then
    # H̄ and C̄ are equal; they must never rise with α.
    assert rows[0.0]["h_bar"] > rows[1.0]["h_bar"] >= rows[2.0]["h_bar"]
    assert rows[0.0]["c_bar"] > rows[1.0]["c_bar"] >= rows[2.0]["c_bar"]


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_predicted_performance_matches_the_measured(results, seed):
    for alpha, row in by_alpha(results[seed]).items():
        error = abs(row["r_hat"] - row["r_bar"]) / row["r_bar"]
        print(f"α = {alpha:g}: R̂ {row['r_hat']:.2f}, R̄ {row['r_bar']:.2f}, error {error:.1%}")
        assert error <= PREDICTION_TOLERANCE, (alpha, row["r_hat"], row["r_bar"])


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_each_policy_is_best_at_its_own_cost_and_close_to_the_best_threshold(results, seed):
    """Figure 3: at its own α no different fitted policy nor the exploration policy does better
    (by more than RIVAL_TOLERANCE); a fitted policy equal to it (the same θ) ties exactly, as
    every policy meets the same disturbances."""
    rows = by_alpha(results[seed])
    exploration = results[seed]["exploration"]
    for alpha, row in rows.items():
        rivals = [exploration["h_bar"] - alpha * exploration["c_bar"]]
        for other_alpha, other in rows.items():
            score = other["h_bar"] - alpha * other["c_bar"]
            if other_alpha == alpha:
                continue
            if other["theta"] == row["theta"]:  # the same policy: a tie, not a win
                assert score == pytest.approx(row["r_bar"], abs=1e-9)
            else:
                rivals.append(score)
        assert max(rivals) <= row["r_bar"] * (1 + RIVAL_TOLERANCE), (alpha, rivals, row["r_bar"])
    for alpha in (1.0, 2.0):
        assert rows[alpha]["r_bar"] >= (1 - ORACLE_TOLERANCE) * rows[alpha]["oracle_r_bar"]


@pytest.mark.slow
def test_reproduce_quick_writes_parseable_outputs(tmp_path):
    out = tmp_path / "quick"
    subprocess.run(
        [sys.executable, "-m", "app.cli", "reproduce", "--out", str(out), "--quick"],
        check=True,
        capture_output=True,
    )
    results = json.loads((out / "results.json").read_text())
    assert [row["alpha"] for row in results["alphas"]] == [0.0, 1.0, 2.0]
    for row in results["alphas"]:
        assert {"theta", "h_bar", "c_bar", "r_bar", "r_hat", "oracle_theta", "oracle_r_bar"} <= set(
            row
        )
        model = row["models"][0]
        n = len(model["centers"])
        assert len(model["P"]) == 2 and len(model["P"][0]) == n and len(model["R"]) == n
        assert not math.isnan(row["h_bar"])
        # The one model schema: what `gyre fit --json` writes and `gyre evaluate --model` reads.
        assert SeedModel.from_dict(model).grounding.n_states == n
    table = (out / "table1.md").read_text()
    assert "| α |" in table and "nan" not in table.lower()
    for figure in ("fig2_transitions.png", "fig3_performance_vs_alpha.png", "fig4_trace.png"):
        assert (out / figure).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_reproduce_reports_each_phase_to_its_end(tmp_path):
    told: list[list] = []

    class Recorded:
        def start(self, phase: str, total: int) -> None:
            told.append([phase, total, 0])

        def advance(self, steps: int = 1, stage: str | None = None) -> None:
            told[-1][2] += steps

    results = reproduce(tmp_path, 0, QUICK, Recorded())
    assert [phase for phase, _, _ in told] == [
        "explore",
        "fit",
        "evaluate",
        "refine oracle",
        "figures",
    ]
    assert all(done == total for _, total, done in told), told
    # Every threshold evaluated is in the results: the coarse grid, +∞ and the refinement.
    assert len(results["oracle"]) == QUICK.oracle_thresholds + 1 + told[3][1]


@pytest.mark.slow
def test_the_findings_come_as_each_step_completes_and_end_as_the_results():
    told: list[tuple] = []

    class Recorded:
        def explored(self, results: dict, transitions) -> None:
            told.append(("explored", len(transitions), copy.deepcopy(results)))

        def fitted(self, results: dict, alpha: float, model) -> None:
            told.append(("fitted", alpha, copy.deepcopy(results)))

        def evaluated(self, results: dict) -> None:
            told.append(("evaluated", None, copy.deepcopy(results)))

    experiment = run_experiment(0, QUICK, findings=Recorded())
    assert [(kind, detail) for kind, detail, _ in told[:4]] == [
        ("explored", len(experiment.transitions)),
        ("fitted", 0.0),
        ("fitted", 1.0),
        ("fitted", 2.0),
    ]
    assert {kind for kind, _, _ in told[4:]} == {"evaluated"}
    # Ours: θ and R̂ with each fit, H̄, C̄ and R̄ with each evaluation; once known, never changed.
    tables = [[row[1:6] for row in table1_rows(results)] for _, _, results in told]
    assert all(cell == PENDING for row in tables[0] for cell in row)
    assert [row[0] != PENDING and row[1] == PENDING for row in tables[3]] == [True] * 3
    for before, after in itertools.pairwise(tables):
        for row_before, row_after in zip(before, after, strict=True):
            for cell_before, cell_after in zip(row_before, row_after, strict=True):
                assert cell_before in (PENDING, cell_after)
    assert PENDING not in str(tables[-1])
    assert told[-1][2] == experiment.results
    assert "seconds" not in experiment.results


def table_row(alpha: float, theta, oracle_theta, a1_always: bool) -> dict:
    numbers = {"h_bar": 27.0, "c_bar": 2.5, "r_bar": 24.5, "r_hat": 24.6, "oracle_r_bar": 24.5}
    return numbers | {
        "alpha": alpha,
        "theta": theta,
        "oracle_theta": oracle_theta,
        "oracle_a1_always": a1_always,
    }


def test_table1_says_where_there_is_no_single_threshold_and_where_thresholds_tie():
    results = {
        "alphas": [
            table_row(0.0, "inf", 28.75, True),
            table_row(1.0, None, 27.17, False),
            table_row(2.0, 27.01, "inf", True),
        ],
        "exploration": {"h_bar": 18.3, "c_bar": 2.1},
        "transitions": 530,
        "seconds": 1.0,
    }
    rows = table1_markdown(results).splitlines()[2:5]
    assert rows[0].startswith("| 0 | ∞ |") and "| a1 always (θ ≥ 28.75) |" in rows[0]
    assert rows[1].startswith("| 1 | no single threshold |") and "| 27.17 |" in rows[1]
    assert rows[2].startswith("| 2 | 27.01 |") and rows[2].count("| ∞ |") == 1
    assert "nan" not in "\n".join(rows).lower()
