"""Runs: exploration, evaluation and control; listing; transitions (JSON, CSV) and frames."""

from __future__ import annotations

import csv
import io

from fastapi.testclient import TestClient

from tests.api.utils import error_fields, explore, wait_for_mode, wait_for_run

FRAMES_PER_REVOLUTION = 8


def test_plan_exploration_records_every_revolution(client: TestClient) -> None:
    run = explore(client, "a1*6,a0*4")
    assert run["status"] == "completed" and run["kind"] == "exploration"
    assert run["schedule"] == "plan" and run["revolutions_planned"] == 10
    assert run["revolutions_done"] == 10 and run["ended_at"] is not None
    transitions = client.get(f"/api/runs/{run['id']}/transitions").json()["items"]
    assert [t["index"] for t in transitions] == list(range(10))
    assert [t["action"] for t in transitions] == ["a1"] * 6 + ["a0"] * 4
    assert [t["cost"] for t in transitions] == [5.0] * 6 + [0.0] * 4
    first, second = transitions[0], transitions[1]
    assert first["start_h_bar"] == first["start_features"][0]
    assert second["start_h_bar"] == first["h_bar"]


def test_paper_and_random_schedules(client: TestClient) -> None:
    paper = client.post(
        "/api/runs/exploration", json={"schedule": "paper", "runs": 1, "k_min": 1, "k_max": 2}
    )
    assert paper.status_code == 201
    # a1^k a0^k a1^k a0^10 for k = 1, 2
    assert paper.json()["revolutions_planned"] == 13 + 16
    assert wait_for_run(client, paper.json()["id"])["revolutions_done"] == 29
    random = client.post(
        "/api/runs/exploration", json={"schedule": "random", "revolutions": 7, "p_a1": 1.0}
    )
    assert random.status_code == 201
    run = wait_for_run(client, random.json()["id"])
    transitions = client.get(f"/api/runs/{run['id']}/transitions").json()["items"]
    actions = [t["action"] for t in transitions]
    assert actions == ["a1"] * 7


def test_transitions_as_csv(client: TestClient) -> None:
    run = explore(client, "a1*3")
    response = client.get(f"/api/runs/{run['id']}/transitions", params={"format": "csv"})
    assert response.headers["content-type"].startswith("text/csv")
    assert "attachment" in response.headers["content-disposition"]
    rows = list(csv.DictReader(io.StringIO(response.text)))
    assert [row["index"] for row in rows] == ["0", "1", "2"]
    assert set(rows[0]) == {"index", "start_h_bar", "action", "h_bar", "cost", "valid"}


def test_frames_are_paged(client: TestClient) -> None:
    run = explore(client, "a1*3")
    page = client.get(f"/api/runs/{run['id']}/frames", params={"offset": 5, "limit": 10}).json()
    assert page["total"] == 3 * FRAMES_PER_REVOLUTION and page["offset"] == 5
    assert [frame["index"] for frame in page["items"]] == list(range(5, 15))
    frame = page["items"][0]
    assert frame["revolution"] == 0 and len(frame["targets"]) == 2
    assert set(frame) == {
        *("index", "t", "h", "ball", "patch", "ok", "targets", "revolution", "video_pts")
    }
    assert client.get(f"/api/runs/{run['id']}/frames", params={"limit": 0}).status_code == 422


def test_list_is_newest_first(client: TestClient) -> None:
    first, second = explore(client, "a0"), explore(client, "a0")
    runs = client.get("/api/runs").json()["items"]
    assert [run["id"] for run in runs] == [second["id"], first["id"]]


def test_a_refused_start_loses_nothing(client: TestClient) -> None:
    running = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": "a1*40"})
    refused = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": "a0"})
    assert refused.status_code == 409 and "in progress" in refused.json()["detail"]
    run = wait_for_run(client, running.json()["id"])
    assert run["status"] == "completed" and run["revolutions_done"] == 40
    assert len(client.get(f"/api/runs/{run['id']}/transitions").json()["items"]) == 40
    assert [r["id"] for r in client.get("/api/runs").json()["items"]] == [run["id"]]


def test_bad_exploration_parameters_name_the_field(client: TestClient) -> None:
    unknown = client.post("/api/runs/exploration", json={"schedule": "spiral"})
    assert unknown.status_code == 422 and "schedule" in unknown.json()["detail"][0]["msg"]
    plan = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": "a7*3"})
    assert plan.status_code == 422 and error_fields(plan) == ["plan"]
    p_a1 = {"schedule": "random", "revolutions": 5, "p_a1": 1.5}
    assert error_fields(client.post("/api/runs/exploration", json=p_a1)) == ["p_a1"]
    k_range = {"schedule": "paper", "k_min": 5, "k_max": 2}
    assert client.post("/api/runs/exploration", json=k_range).status_code == 422
    assert client.get("/api/runs").json()["items"] == []


def test_evaluation_summarises_h_c_and_r(client: TestClient) -> None:
    policy = client.post("/api/policies", json={"kind": "constant", "action": "a1"}).json()
    body = {"policy_id": policy["id"], "revolutions": 12, "alpha": 2.0}
    response = client.post("/api/runs/evaluation", json=body)
    assert response.status_code == 201 and response.json()["kind"] == "evaluation"
    run = wait_for_run(client, response.json()["id"])
    assert run["status"] == "completed" and run["revolutions_done"] == 12
    assert run["policy_id"] == policy["id"] and run["alpha"] == 2.0
    transitions = client.get(f"/api/runs/{run['id']}/transitions").json()["items"]
    valid = [t for t in transitions if t["valid"]]
    h_bar = sum(t["h_bar"] for t in valid) / len(valid)
    assert run["c_bar"] == 5.0
    assert abs(run["h_bar"] - h_bar) < 1e-9
    assert abs(run["r_bar"] - (h_bar - 2.0 * 5.0)) < 1e-9


def test_evaluation_errors(client: TestClient) -> None:
    missing = client.post("/api/runs/evaluation", json={"policy_id": 99, "alpha": 1.0})
    assert missing.status_code == 404 and "policy 99" in missing.json()["detail"]
    policy = client.post("/api/policies", json={"kind": "constant", "action": "a0"}).json()
    negative = {"policy_id": policy["id"], "alpha": -1.0}
    assert error_fields(client.post("/api/runs/evaluation", json=negative)) == ["alpha"]
    zero = {"policy_id": policy["id"], "alpha": 1.0, "revolutions": 0}
    assert error_fields(client.post("/api/runs/evaluation", json=zero)) == ["revolutions"]


def test_control_runs_until_stopped(client: TestClient) -> None:
    policy = client.post("/api/policies", json={"kind": "threshold", "theta": 15.0}).json()
    response = client.post("/api/runs/control", json={"policy_id": policy["id"]})
    assert response.status_code == 201
    run = response.json()
    assert run["kind"] == "control" and run["revolutions_planned"] is None
    assert wait_for_mode(client, "control")["run_id"] == run["id"]
    busy = client.post("/api/runs/control", json={"policy_id": policy["id"]})
    assert busy.status_code == 409
    client.post("/api/rig/stop")
    assert wait_for_run(client, run["id"])["status"] == "aborted"
    assert client.post("/api/runs/control", json={"policy_id": 42}).status_code == 404


def test_unknown_runs_are_404(client: TestClient) -> None:
    for path in ("/api/runs/7", "/api/runs/7/transitions", "/api/runs/7/frames"):
        response = client.get(path)
        assert response.status_code == 404 and "run 7" in response.json()["detail"]


def test_a_rig_filter_with_nul_is_422_naming_it(client: TestClient) -> None:
    """PostgreSQL cannot compare text with NUL: the list was a 500 there."""
    for path in ("/api/runs", "/api/models"):
        answer = client.get(path, params={"rig": "sim\x00"})
        assert answer.status_code == 422 and error_fields(answer) == ["rig"]
