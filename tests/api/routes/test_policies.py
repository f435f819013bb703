"""Policies: model, threshold and constant; activation; their errors."""

from __future__ import annotations

from fastapi.testclient import TestClient

from tests.api.utils import error_fields


def test_threshold_and_constant_policies(client: TestClient) -> None:
    threshold = client.post("/api/policies", json={"kind": "threshold", "theta": 17.5})
    assert threshold.status_code == 201
    assert threshold.json()["params"] == {"theta": 17.5} and not threshold.json()["active"]
    constant = client.post("/api/policies", json={"kind": "constant", "action": "a1"}).json()
    assert constant["params"] == {"action": "a1"} and constant["model_id"] is None
    assert "a1" in constant["label"]
    listed = client.get("/api/policies").json()
    assert [p["id"] for p in listed] == [constant["id"], threshold.json()["id"]]


def test_activation_keeps_one_policy_active(client: TestClient) -> None:
    first = client.post("/api/policies", json={"kind": "constant", "action": "a0"}).json()
    second = client.post("/api/policies", json={"kind": "constant", "action": "a1"}).json()
    assert client.post(f"/api/policies/{first['id']}/activate").json()["active"]
    assert client.post(f"/api/policies/{second['id']}/activate").json()["active"]
    active = {p["id"]: p["active"] for p in client.get("/api/policies").json()}
    assert active == {first["id"]: False, second["id"]: True}
    assert client.get("/api/rig").json()["active_policy_id"] == second["id"]


def test_policy_errors(client: TestClient) -> None:
    missing_model = client.post("/api/policies", json={"kind": "model", "model_id": 3})
    assert missing_model.status_code == 404 and "model 3" in missing_model.json()["detail"]
    assert client.post("/api/policies", json={"kind": "lookup"}).status_code == 422
    bad_action = client.post("/api/policies", json={"kind": "constant", "action": "a2"})
    assert error_fields(bad_action) == ["action"]
    assert client.post("/api/policies/5/activate").status_code == 404
    assert client.get("/api/policies").json() == []
