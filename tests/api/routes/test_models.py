"""Models: a fit in the worker process from a run's stored transitions, and its errors."""

from __future__ import annotations

import copy
import json
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from typer.testing import CliRunner

from app.cli import cli
from app.config import Settings
from app.experiments.dataset import write_transitions_csv
from app.main import create_app
from app.storage import queries
from app.storage.models import ModelRow, Run
from app.vision.features import FEATURE_NAMES
from tests.api.conftest import FAST_SIM_SPEED
from tests.api.utils import (
    TEST_ACCESS,
    add_run_without_richer_features,
    error_fields,
    explore,
    operator_client,
    wait_for_job,
    wait_for_run,
)

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def explored(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[TestClient, int]]:
    """One app for the module (fits share its worker process) with an exploration recorded."""
    directory: Path = tmp_path_factory.mktemp("models")
    settings = Settings(
        db_url=f"sqlite:///{directory / 'gyre.db'}", sim_speed=FAST_SIM_SPEED, **TEST_ACCESS
    )
    with operator_client(create_app(settings)) as client:
        yield client, explore(client, "a1*15,a0*10,a1*8,a0*12")["id"]


def test_fit_returns_the_stored_model(explored: tuple[TestClient, int]) -> None:
    client, run_id = explored
    body = {"run_ids": [run_id], "alpha": 1.0, "n_states": 4, "seeds": [0, 1]}
    response = client.post("/api/models", json=body)
    assert response.status_code == 201, response.text
    model = response.json()
    assert model["run_ids"] == [run_id] and model["alpha"] == 1.0 and model["n_states"] == 4
    assert model["method"] == "kmeans" and model["seeds"] == [0, 1]
    assert model["transitions_used"] == 45 and model["r_hat"] is not None
    assert not (model["theta_is_infinite"] and model["theta"] is not None)
    assert [seed["seed"] for seed in model["per_seed"]] == [0, 1]
    seed = model["per_seed"][0]
    assert len(seed["centers"]) == 4 and len(seed["policy"]) == 4
    assert len(seed["P"]) == 2 and len(seed["P"][0]) == 4 and len(seed["R"][0]) == 2
    assert sum(sum(sum(row) for row in action) for action in seed["counts"]) <= 45
    assert client.get(f"/api/models/{model['id']}").json() == model
    assert client.get("/api/models").json()["items"][0] == model


def test_uniform_grid_has_one_grounding(explored: tuple[TestClient, int]) -> None:
    client, run_id = explored
    body = {"run_ids": [run_id], "alpha": 0.5, "n_states": 3, "method": "uniform"}
    model = client.post("/api/models", json=body).json()
    assert model["method"] == "uniform" and [s["seed"] for s in model["per_seed"]] == [None]


def test_more_states_than_the_data_allows_is_422_on_n_states(
    explored: tuple[TestClient, int],
) -> None:
    client, run_id = explored
    response = client.post("/api/models", json={"run_ids": [run_id], "alpha": 1, "n_states": 100})
    assert response.status_code == 422 and error_fields(response) == ["n_states"]
    assert "100" in response.json()["detail"][0]["msg"]


def test_bad_fit_parameters(explored: tuple[TestClient, int]) -> None:
    client, run_id = explored
    negative = client.post("/api/models", json={"run_ids": [run_id], "alpha": -0.1})
    assert negative.status_code == 422 and error_fields(negative) == ["alpha"]
    method = client.post("/api/models", json={"run_ids": [run_id], "alpha": 1, "method": "pca"})
    assert error_fields(method) == ["method"]
    assert error_fields(client.post("/api/models", json={"run_ids": [], "alpha": 1})) == ["run_ids"]


def test_a_run_without_transitions_is_422_on_run_ids(explored: tuple[TestClient, int]) -> None:
    client, _ = explored
    with client.app.state.session_factory.begin() as session:
        empty = Run(kind="exploration", status="aborted", params={}, revolutions_done=0)
        session.add(empty)
    response = client.post("/api/models", json={"run_ids": [empty.id], "alpha": 1})
    assert response.status_code == 422 and error_fields(response) == ["run_ids"]


def test_unknown_ids_are_404(explored: tuple[TestClient, int]) -> None:
    client, run_id = explored
    response = client.post("/api/models", json={"run_ids": [run_id, 404], "alpha": 1})
    assert response.status_code == 404 and "[404]" in response.json()["detail"]
    assert client.get("/api/models/404").status_code == 404


def test_a_model_policy_runs_and_reports_its_state(explored: tuple[TestClient, int]) -> None:
    client, run_id = explored
    body = {"run_ids": [run_id], "alpha": 1.0, "n_states": 4, "seeds": [0]}
    model = client.post("/api/models", json=body).json()
    policy = client.post("/api/policies", json={"kind": "model", "model_id": model["id"]})
    assert policy.status_code == 201
    params = policy.json()["params"]
    assert params["theta"] == model["theta"]
    evaluation = {"policy_id": policy.json()["id"], "revolutions": 5, "alpha": 1.0}
    with client.websocket_connect("/api/live") as websocket:
        run_id = client.post("/api/runs/evaluation", json=evaluation).json()["id"]
        revolutions: list[dict] = []
        while len(revolutions) < 5:
            message = websocket.receive_json()
            if message["type"] == "revolution" and message["run_id"] == run_id:
                revolutions.append(message)
    assert all(r["state"] in range(4) for r in revolutions if r["valid"])
    assert wait_for_run(client, run_id)["r_bar"] is not None


def test_a_model_on_richer_features_is_a_table_policy_that_runs(
    explored: tuple[TestClient, int],
) -> None:
    client, run_id = explored
    body = {
        "run_ids": [run_id],
        "alpha": 1.0,
        "n_states": 4,
        "seeds": [0],
        "method": "product",
        "features": ["h_bar", "phase", "prev_action"],
    }
    response = client.post("/api/models", json=body)
    assert response.status_code == 201, response.text
    model = response.json()
    assert model["features"] == ["h_bar", "phase_cos", "phase_sin", "prev_action"]
    assert model["theta"] is None and not model["theta_is_infinite"]
    seed = model["per_seed"][0]
    assert len(seed["centers"][0]) == 4 and len(seed["mean"]) == 4
    assert sorted({c[3] for c in seed["centers"]}) == [0.0, 1.0]
    policy = client.post("/api/policies", json={"kind": "model", "model_id": model["id"]}).json()
    assert "state table" in policy["label"]
    evaluation = {"policy_id": policy["id"], "revolutions": 6, "alpha": 1.0}
    run = client.post("/api/runs/evaluation", json=evaluation).json()
    done = wait_for_run(client, run["id"])
    assert done["status"] == "completed" and done["r_bar"] is not None


def test_a_feature_the_runs_lack_is_422_naming_it(explored: tuple[TestClient, int]) -> None:
    """A run recorded before the richer features has H̄ and std H only; it refits with those."""
    client, _ = explored
    with client.app.state.session_factory.begin() as session:
        old = add_run_without_richer_features(session)
    body = {"run_ids": [old.id], "alpha": 1.0, "n_states": 3, "seeds": [0]}
    refit = client.post("/api/models", json=body | {"features": ["h_bar", "h_std"]})
    assert refit.status_code == 201, refit.text
    assert refit.json()["features"] == ["h_bar", "h_std"]
    assert refit.json()["transitions_used"] == 30
    lacking = client.post("/api/models", json=body | {"features": ["h_bar", "phase"]})
    assert lacking.status_code == 422 and error_fields(lacking) == ["features"]
    assert "'phase'" in lacking.json()["detail"][0]["msg"]
    assert f"run {old.id}" in lacking.json()["detail"][0]["msg"]
    unknown = client.post("/api/models", json=body | {"features": ["speed"]})
    assert unknown.status_code == 422
    assert unknown.json()["detail"][0]["loc"][:2] == ["body", "features"]


def fit_messages_until_done(websocket) -> list[dict]:
    """The `fit` messages of WS /api/live up to the end of a fit job."""
    jobs: list[dict] = []
    while not jobs or jobs[-1]["status"] == "running":
        message = websocket.receive_json()
        if message["type"] == "fit":
            jobs.append(message["job"])
    return jobs


def test_a_fit_job_reports_each_stage_live_and_ends_with_its_model(
    explored: tuple[TestClient, int],
) -> None:
    client, run_id = explored
    body = {"run_ids": [run_id], "alpha": 1.0, "n_states": 4, "seeds": [0, 3]}
    with client.websocket_connect("/api/live") as websocket:
        response = client.post("/api/models/jobs", json=body)
        assert response.status_code == 202, response.text
        job = response.json()
        assert job["status"] == "running" and job["model_id"] is None
        live = fit_messages_until_done(websocket)
    assert {m["id"] for m in live} == {job["id"]}
    stages = [m["stage"] for m in live if m["done"] > 0]
    assert stages[:3] == [
        "seed 0: grounded 4 states",
        "seed 0: estimated the MDP",
        "seed 0: solved by policy iteration",
    ]
    # On H̄ alone k-means is exact: seed 3 finds seed 0's states again, in one step of three.
    assert stages[3] == "seed 3: the states of seed 0 (exact k-means in one dimension)"
    assert [m["done"] for m in live if m["done"] > 0] == [1, 2, 3, 6, 6]
    assert live[-1]["total"] == 6 and live[-1]["status"] == "done"
    done = wait_for_job(client, job["id"])
    assert done == live[-1]
    model = client.get(f"/api/models/{done['model_id']}").json()
    assert model["run_ids"] == [run_id] and model["seeds"] == [0, 3]


def test_the_synchronous_fit_reports_its_stages_live_too(explored: tuple[TestClient, int]) -> None:
    client, run_id = explored
    body = {"run_ids": [run_id], "alpha": 2.0, "n_states": 3, "seeds": [4]}
    with client.websocket_connect("/api/live") as websocket:
        model = client.post("/api/models", json=body).json()
        live = fit_messages_until_done(websocket)
    assert live[-1]["status"] == "done" and live[-1]["model_id"] == model["id"]
    assert live[-1]["done"] == live[-1]["total"] == 3


def test_a_fit_job_that_cannot_fit_fails_naming_the_field(explored: tuple[TestClient, int]) -> None:
    client, run_id = explored
    missing = client.post("/api/models/jobs", json={"run_ids": [run_id + 999], "alpha": 1.0})
    assert missing.status_code == 404 and "not found" in missing.json()["detail"]
    body = {"run_ids": [run_id], "alpha": 1.0, "n_states": 200, "seeds": [0]}
    job = client.post("/api/models/jobs", json=body).json()
    failed = wait_for_job(client, job["id"])
    assert failed["status"] == "failed" and failed["error"].startswith("n_states")
    assert failed["error_field"] == "n_states"
    assert failed["model_id"] is None
    assert client.get("/api/models/jobs/999999").status_code == 404


def test_regions_give_each_cell_of_a_grid_the_state_and_action_of_the_seeds_table(
    explored: tuple[TestClient, int],
) -> None:
    client, run_id = explored
    body = {"run_ids": [run_id], "alpha": 1.0, "n_states": 4, "seeds": [0, 1]}
    model = client.post("/api/models", json=body | {"features": ["h_bar", "phase"]}).json()
    grid = {"y": "phase_cos", "x_min": 0, "x_max": 40, "y_min": -1, "y_max": 1, "nx": 10, "ny": 4}
    response = client.get(f"/api/models/{model['id']}/regions", params=grid | {"seed_index": 1})
    assert response.status_code == 200, response.text
    regions = response.json()
    assert (regions["x_column"], regions["y_column"], regions["seed"]) == ("h_bar", "phase_cos", 1)
    assert regions["x"][0] == pytest.approx(2.0) and regions["y"] == pytest.approx(
        [-0.75, -0.25, 0.25, 0.75]
    )
    seed = model["per_seed"][1]
    assert regions["reads"] == ["h_bar", "phase_cos", "phase_sin"]
    assert regions["held"] == {"phase_sin": pytest.approx(seed["mean"][2])}
    assert [len(row) for row in regions["states"]] == [10] * 4
    cells = [
        (state, action)
        for states, actions in zip(regions["states"], regions["actions"], strict=True)
        for state, action in zip(states, actions, strict=True)
    ]
    assert len({state for state, _ in cells}) > 1
    for state, action in cells:
        if seed["policy"][state] >= 0:  # a state without an action takes its nearest acting one's
            assert action == ["a0", "a1"][seed["policy"][state]]


def test_bad_regions_queries_are_422_naming_the_parameter(explored: tuple[TestClient, int]) -> None:
    client, run_id = explored
    body = {"run_ids": [run_id], "alpha": 1.0, "n_states": 3, "seeds": [0]}
    model_id = client.post("/api/models", json=body).json()["id"]
    grid = {"y": "h_slope", "x_min": 0, "x_max": 40, "y_min": -1, "y_max": 1}
    regions = f"/api/models/{model_id}/regions"
    assert client.get(regions, params=grid).status_code == 200
    for change, field in (
        ({"y": "speed"}, "y"),
        ({"x_max": 0}, "x_max"),
        ({"y_max": "nan"}, "y_max"),
        ({"y_max": 1.7976931348623157e308}, "y_max"),  # its cells' centres overflowed to ∞
        ({"x_min": -1.7976931348623157e308}, "x_min"),
        ({"nx": 201}, "nx"),
        ({"seed_index": 1}, "seed_index"),
    ):
        response = client.get(regions, params=grid | change)
        assert response.status_code == 422, change
        assert [item["loc"] for item in response.json()["detail"]] == [["query", field]]
    assert client.get("/api/models/999999/regions", params=grid).status_code == 404


def test_regions_of_a_seed_whose_every_state_is_a_dead_end_are_422(
    explored: tuple[TestClient, int],
) -> None:
    """Such a seed has no table to colour a plot with (every state masked, say)."""
    client, run_id = explored
    body = {"run_ids": [run_id], "alpha": 1.0, "n_states": 3, "seeds": [0, 1]}
    model_id = client.post("/api/models", json=body).json()["id"]
    with client.app.state.session_factory.begin() as session:
        row = session.get(ModelRow, model_id)
        fit = copy.deepcopy(row.fit)
        fit["seed_models"][1]["policy"] = [-1, -1, -1]
        row.fit = fit
    grid = {"y": "h_slope", "x_min": 0, "x_max": 40, "y_min": -1, "y_max": 1}
    regions = f"/api/models/{model_id}/regions"
    assert client.get(regions, params=grid | {"seed_index": 0}).status_code == 200
    response = client.get(regions, params=grid | {"seed_index": 1})
    assert response.status_code == 422
    assert [item["loc"] for item in response.json()["detail"]] == [["query", "seed_index"]]
    assert "no state with an action" in response.json()["detail"][0]["msg"]


# The bound of R̂ against R̄ that tests/service/test_workflow.py and the reproduction hold.
PREDICTION_TOLERANCE = 0.05


def test_a_rig_whose_a1_costs_3_predicts_r_bar_in_the_api_and_the_cli(tmp_path: Path) -> None:
    """The rig file's a1_cost reaches the fit: R̂ (API and `gyre fit`) within 5 % of R̄. At α = 2
    the paper's cost of 5 would predict 4 px per a1 revolution too little, about 8 % of R̄."""
    rig_file = tmp_path / "rig.toml"
    rig_file.write_text('kind = "sim"\n\n[actions]\na1_cost = 3.0\n')
    settings = Settings(
        db_url=f"sqlite:///{tmp_path / 'gyre.db'}",
        rig=str(rig_file),
        sim_speed=FAST_SIM_SPEED,
        frontend_dir=tmp_path / "no-frontend",
        **TEST_ACCESS,
    )
    with operator_client(create_app(settings)) as client:
        response = client.post("/api/runs/exploration", json={"schedule": "paper"})
        explored = wait_for_run(client, response.json()["id"])
        assert explored["status"] == "completed"
        model = client.post("/api/models", json={"run_ids": [explored["id"]], "alpha": 2.0})
        assert model.status_code == 201, model.text
        model = model.json()
        policy = client.post("/api/policies", json={"kind": "model", "model_id": model["id"]})
        body = {"policy_id": policy.json()["id"], "revolutions": 1000, "alpha": 2.0}
        started = client.post("/api/runs/evaluation", json=body)
        evaluation = wait_for_run(client, started.json()["id"])
        with client.app.state.session_factory() as session:
            transitions = queries.transition_set(session, [explored["id"]], FEATURE_NAMES)
    assert set(transitions.cost[transitions.action == 1]) == {3.0}
    r_bar = evaluation["r_bar"]
    print(f"R̂ {model['r_hat']:.3f}, R̄ {r_bar:.3f} (C̄ {evaluation['c_bar']:.3f})")
    assert abs(model["r_hat"] - r_bar) <= PREDICTION_TOLERANCE * abs(r_bar)

    data = tmp_path / "transitions.csv"
    write_transitions_csv(transitions, data)
    cli_fit = CliRunner().invoke(cli, ["fit", str(data), "--alpha", "2", "--json", "--quiet"])
    assert cli_fit.exit_code == 0, cli_fit.output
    assert json.loads(cli_fit.output)["r_hat"] == pytest.approx(model["r_hat"])
