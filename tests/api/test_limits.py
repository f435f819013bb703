"""Bounded inputs: every count, size, id and type limit answers 413 or 422 naming the field."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.main import create_app
from tests.api.utils import TEST_ACCESS, explore, operator_client

INT64_MAX = 2**63 - 1
MAX_ID = 2**53 - 1  # ids: within int64, and exact as the UI's JavaScript numbers


def named_fields(response) -> set[str]:
    """Every name in the `loc` of a 422's validation errors (body fields, list indices aside)."""
    assert response.status_code == 422, response.text
    return {str(part) for item in response.json()["detail"] for part in item["loc"]}


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"schedule": "plan", "plan": "a1*1000000000000"}, "plan"),
        ({"schedule": "plan", "plan": "a1*100001"}, "plan"),
        ({"schedule": "plan", "plan": "a1*99999,a0*2"}, "plan"),
        ({"schedule": "plan", "plan": "a1*60000,a0*40001"}, "plan"),
        ({"schedule": "paper", "runs": 7, "k_min": 1, "k_max": 100}, "runs"),
        ({"schedule": "random", "revolutions": 100_001}, "revolutions"),
        ({"schedule": "random", "revolutions": 10, "seed": 2**32}, "seed"),
    ],
)
def test_schedules_past_100k_revolutions_are_refused_before_they_are_built(
    client: TestClient, body: dict, field: str
) -> None:
    assert field in named_fields(client.post("/api/runs/exploration", json=body))
    assert client.get("/api/rig").json()["mode"] == "idle"


def test_the_largest_plan_is_accepted(client: TestClient) -> None:
    response = client.post(
        "/api/runs/exploration", json={"schedule": "plan", "plan": "a1*60000,a0*40000"}
    )
    assert response.status_code == 201, response.text
    assert response.json()["revolutions_planned"] == 100_000
    client.post("/api/rig/stop")


def test_an_evaluation_past_100k_revolutions_is_refused(client: TestClient) -> None:
    policy = client.post("/api/policies", json={"kind": "constant", "action": "a0"}).json()
    response = client.post(
        "/api/runs/evaluation", json={"policy_id": policy["id"], "revolutions": 100_001, "alpha": 1}
    )
    assert "revolutions" in named_fields(response)


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"n_states": 201}, "n_states"),
        ({"seeds": list(range(21))}, "seeds"),
        ({"n_states": 100, "seeds": list(range(11))}, "seeds"),  # 1100 > 1000
        ({"seeds": [2**32]}, "seeds"),
        ({"run_ids": list(range(1, 102))}, "run_ids"),
        ({"run_ids": [INT64_MAX + 1]}, "run_ids"),
        ({"run_ids": [MAX_ID + 1]}, "run_ids"),
        ({"run_ids": [0]}, "run_ids"),
        ({"alpha": 1e7}, "alpha"),
    ],
)
def test_fit_bounds(client: TestClient, changes: dict, field: str) -> None:
    body = {"run_ids": [1], "alpha": 1.0, "n_states": 10} | changes
    assert field in named_fields(client.post("/api/models", json=body))


@pytest.mark.parametrize(
    "path",
    [
        "/api/runs/{id}",
        "/api/runs/{id}/transitions",
        "/api/runs/{id}/frames",
        "/api/models/{id}",
    ],
)
@pytest.mark.parametrize("id_", [MAX_ID + 1, INT64_MAX + 1, 10**30, 0, -1])
def test_ids_outside_int64_in_paths_are_422(client: TestClient, path: str, id_: int) -> None:
    response = client.get(path.format(id=id_))
    assert "run_id" in named_fields(response) or "model_id" in named_fields(response)


def test_the_largest_id_is_simply_not_found(client: TestClient) -> None:
    assert client.get(f"/api/runs/{MAX_ID}").status_code == 404
    assert client.post(f"/api/policies/{MAX_ID}/activate").status_code == 404
    assert "policy_id" in named_fields(client.post(f"/api/policies/{INT64_MAX + 1}/activate"))
    response = client.post("/api/runs/control", json={"policy_id": INT64_MAX + 1})
    assert "policy_id" in named_fields(response)


def test_a_word_where_an_id_goes_is_no_id(client: TestClient) -> None:
    """`/api/runs/control` has POST only: GET is 405 naming it, not a run id "control" (422)."""
    for path, allowed in [("/api/runs/control", "POST"), ("/api/models/jobs", "POST")]:
        response = client.get(path)
        assert response.status_code == 405, response.text
        assert response.headers["allow"] == allowed
    assert client.get("/api/runs/abc").status_code == 404
    assert client.get("/api/models/1.5").status_code == 404
    assert client.post("/api/policies/x/activate").status_code == 404
    assert "run_ids" in named_fields(client.get(f"/api/datasets?run_ids={MAX_ID + 1}"))


@pytest.mark.parametrize(
    ("path", "body", "field"),
    [
        ("/api/policies", {"kind": "threshold", "theta": False}, "theta"),
        ("/api/policies", {"kind": "threshold", "theta": "27.5"}, "theta"),
        ("/api/policies", {"kind": "model", "model_id": "1"}, "model_id"),
        ("/api/runs/exploration", {"schedule": "random", "revolutions": "7"}, "revolutions"),
        ("/api/runs/exploration", {"schedule": "random", "revolutions": True}, "revolutions"),
        ("/api/runs/exploration", {"schedule": "random", "revolutions": 7.5}, "revolutions"),
        ("/api/runs/control", {"policy_id": True}, "policy_id"),
        ("/api/models", {"run_ids": [1], "alpha": True}, "alpha"),
    ],
)
def test_a_bool_is_not_a_number_and_a_string_is_not_an_int(
    client: TestClient, path: str, body: dict, field: str
) -> None:
    assert field in named_fields(client.post(path, json=body))


def test_vision_thresholds_are_strict(client: TestClient) -> None:
    thresholds = client.get("/api/vision/thresholds").json()
    response = client.put("/api/vision/thresholds", json=thresholds | {"min_brightness": True})
    assert "min_brightness" in named_fields(response)
    assert client.get("/api/vision/thresholds").json() == thresholds


def test_numbers_are_read_as_json_schema_reads_them(client: TestClient) -> None:
    # A real number may be written as an integer, and an integer with a zero fraction (7.0).
    response = client.post("/api/policies", json={"kind": "threshold", "theta": 27})
    assert response.status_code == 201 and response.json()["params"]["theta"] == 27.0
    response = client.post("/api/runs/exploration", json={"schedule": "random", "revolutions": 2.0})
    assert response.status_code == 201 and response.json()["revolutions_planned"] == 2


@pytest.mark.parametrize("plan", ["a2*3", "a1*0", "a1*x", "a1,,a0", "a1*1000000"])
def test_the_schema_says_what_a_plan_looks_like(client: TestClient, plan: str) -> None:
    assert "plan" in named_fields(
        client.post("/api/runs/exploration", json={"schedule": "plan", "plan": plan})
    )
    pattern = client.get("/openapi.json").json()["components"]["schemas"]["PlanExploration"]
    assert pattern["properties"]["plan"]["pattern"].startswith("^")


def test_a_body_over_the_limit_is_413_json(client: TestClient) -> None:
    plan = "a0," * 400_000  # 1.2 MB > 1 MiB
    response = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": plan})
    assert response.status_code == 413
    assert response.json() == {"detail": "request body larger than 1048576 bytes"}


def test_a_streamed_body_is_counted_too(tmp_path) -> None:
    settings = Settings(
        db_url=f"sqlite:///{tmp_path / 'gyre.db'}",
        frontend_dir=tmp_path / "none",
        max_body_bytes=1000,
        **TEST_ACCESS,
    )

    def chunks():
        for _ in range(30):
            yield b" " * 100  # JSON whitespace: only the byte count can refuse it

    with operator_client(create_app(settings)) as client:
        response = client.post(
            "/api/policies", content=chunks(), headers={"Content-Type": "application/json"}
        )
        assert "content-length" not in response.request.headers
        assert response.status_code == 413
        assert response.json() == {"detail": "request body larger than 1000 bytes"}
        small = client.post("/api/policies", json={"kind": "constant", "action": "a1"})
        assert small.status_code == 201


def test_a_fit_past_the_transition_cap_is_refused_naming_the_runs(settings: Settings) -> None:
    capped = settings.model_copy(update={"max_fit_transitions": 6})
    with operator_client(create_app(capped)) as client:
        runs = [explore(client, "a1*3,a0*1")["id"] for _ in range(2)]
        body = {"run_ids": runs, "alpha": 1.0, "n_states": 2}
        refused = client.post("/api/models", json=body)
        assert "run_ids" in named_fields(refused)
        assert "8 transitions, more than 6" in refused.text
        assert client.post("/api/models", json=body | {"run_ids": runs[:1]}).status_code == 201
