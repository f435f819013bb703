"""Policies: model, threshold and constant; activation; their errors."""

from __future__ import annotations

from fastapi.testclient import TestClient

from tests.api.utils import error_fields, wait_for_mode, wait_for_revolutions, wait_for_run


def test_threshold_and_constant_policies(client: TestClient) -> None:
    threshold = client.post("/api/policies", json={"kind": "threshold", "theta": 17.5})
    assert threshold.status_code == 201
    assert threshold.json()["params"] == {"theta": 17.5} and not threshold.json()["active"]
    constant = client.post("/api/policies", json={"kind": "constant", "action": "a1"}).json()
    assert constant["params"] == {"action": "a1"} and constant["model_id"] is None
    assert "a1" in constant["label"]
    listed = client.get("/api/policies").json()["items"]
    assert [p["id"] for p in listed] == [constant["id"], threshold.json()["id"]]


def test_activation_keeps_one_policy_active(client: TestClient) -> None:
    first = client.post("/api/policies", json={"kind": "constant", "action": "a0"}).json()
    second = client.post("/api/policies", json={"kind": "constant", "action": "a1"}).json()
    assert client.post(f"/api/policies/{first['id']}/activate").json()["active"]
    assert client.post(f"/api/policies/{second['id']}/activate").json()["active"]
    active = {p["id"]: p["active"] for p in client.get("/api/policies").json()["items"]}
    assert active == {first["id"]: False, second["id"]: True}
    assert client.get("/api/rig").json()["active_policy_id"] == second["id"]


def test_policy_errors(client: TestClient) -> None:
    missing_model = client.post("/api/policies", json={"kind": "model", "model_id": 3})
    assert missing_model.status_code == 404 and "model 3" in missing_model.json()["detail"]
    assert client.post("/api/policies", json={"kind": "lookup"}).status_code == 422
    bad_action = client.post("/api/policies", json={"kind": "constant", "action": "a2"})
    assert error_fields(bad_action) == ["action"]
    assert client.post("/api/policies/5/activate").status_code == 404
    assert client.get("/api/policies").json()["items"] == []


def test_activating_a_policy_switches_a_running_control_run_without_a_hold(
    client: TestClient,
) -> None:
    always_a1 = client.post("/api/policies", json={"kind": "constant", "action": "a1"}).json()
    always_a0 = client.post("/api/policies", json={"kind": "constant", "action": "a0"}).json()
    no_active = client.post("/api/runs/control", json={})
    assert no_active.status_code == 409 and "policy_id" in no_active.json()["detail"]

    client.post(f"/api/policies/{always_a1['id']}/activate")
    first = client.post("/api/runs/control", json={}).json()  # the active policy
    assert first["policy_id"] == always_a1["id"]
    wait_for_revolutions(client, first["id"], 4)
    client.post(f"/api/policies/{always_a0['id']}/activate")

    first = wait_for_run(client, first["id"])
    assert first["status"] == "completed" and first["reason"] == f"replaced by {always_a0['label']}"
    rig = wait_for_mode(client, "control")
    second = rig["run"]
    assert second["policy_id"] == always_a0["id"] and second["kind"] == "control"
    wait_for_revolutions(client, second["id"], 3)
    client.post("/api/rig/stop")
    assert wait_for_run(client, second["id"])["status"] == "aborted"

    before = client.get(f"/api/runs/{first['id']}/transitions").json()["items"]
    after = client.get(f"/api/runs/{second['id']}/transitions").json()["items"]
    assert {t["action"] for t in before} == {"a1"} and {t["action"] for t in after} == {"a0"}
    # Back to back: the second run starts where the first ended, with no hold revolution between.
    assert after[0]["start_h_bar"] == before[-1]["h_bar"]
    runs = client.get("/api/runs").json()["items"]
    assert [r["id"] for r in runs] == [second["id"], first["id"]]


def test_a_stop_while_a_switch_is_queued_ends_both_runs(client: TestClient) -> None:
    always_a1 = client.post("/api/policies", json={"kind": "constant", "action": "a1"}).json()
    always_a0 = client.post("/api/policies", json={"kind": "constant", "action": "a0"}).json()
    first = client.post("/api/runs/control", json={"policy_id": always_a1["id"]}).json()
    rig = client.app.state.rig
    rig.loop.close()  # from here the test ticks the loop, so the switch stays queued
    rig.loop.run_revolutions(2)
    client.post(f"/api/policies/{always_a0['id']}/activate")
    runs = client.get("/api/runs").json()["items"]
    queued = next(r for r in runs if r["policy_id"] == always_a0["id"])
    client.post("/api/rig/stop")
    rig.loop.run_revolutions(2)

    assert wait_for_run(client, queued["id"])["status"] == "aborted"
    assert wait_for_run(client, first["id"])["status"] == "aborted"
    assert client.get("/api/rig").json()["mode"] == "idle" and rig.run is None
    assert client.get(f"/api/runs/{queued['id']}/transitions").json()["items"] == []
