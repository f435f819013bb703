"""Helpers for API tests: authenticated clients, start runs and wait for them to end."""

from __future__ import annotations

import time

from fastapi import FastAPI
from fastapi.testclient import TestClient

OPERATOR_TOKEN = "operator-token-of-the-tests"
VIEWER_TOKEN = "viewer-token-of-the-tests"
OPERATOR_HEADERS = {"Authorization": f"Bearer {OPERATOR_TOKEN}"}
# Settings fields for a test server: known tokens, and TestClient's Host ("testserver") allowed.
TEST_ACCESS = {
    "token": OPERATOR_TOKEN,
    "viewer_token": VIEWER_TOKEN,
    "allowed_hosts": ["testserver"],
}


def operator_client(app: FastAPI) -> TestClient:
    """A TestClient sending the operator token with every request and WebSocket handshake."""
    return TestClient(app, headers=OPERATOR_HEADERS)


def wait_for_run(client: TestClient, run_id: int, timeout_s: float = 60.0) -> dict:
    """Poll the run until it is no longer running; return it."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        run = client.get(f"/api/runs/{run_id}").json()
        if run["status"] != "running":
            return run
        time.sleep(0.05)
    raise TimeoutError(f"run {run_id} still running after {timeout_s} s")


def wait_for_revolutions(
    client: TestClient, run_id: int, revolutions: int, timeout_s: float = 30.0
) -> dict:
    """Poll the run until that many of its revolutions are recorded; return it."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        run = client.get(f"/api/runs/{run_id}").json()
        if run["revolutions_done"] >= revolutions:
            return run
        time.sleep(0.02)
    raise TimeoutError(f"run {run_id} recorded fewer than {revolutions} revolutions")


def wait_for_mode(client: TestClient, mode: str, timeout_s: float = 10.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        rig = client.get("/api/rig").json()
        if rig["mode"] == mode:
            return rig
        time.sleep(0.02)
    raise TimeoutError(f"rig not in mode {mode} after {timeout_s} s")


def explore(client: TestClient, plan: str = "a1*20,a0*15") -> dict:
    """Run an explicit plan to its end and return the finished run."""
    response = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": plan})
    assert response.status_code == 201, response.text
    return wait_for_run(client, response.json()["id"])


def error_fields(response) -> list[str]:
    """The body fields named by a 422's validation errors."""
    return [str(item["loc"][-1]) for item in response.json()["detail"]]


def wait_for_first_frame(client: TestClient, timeout_s: float = 10.0) -> None:
    """Wait until the loop has read a frame (the camera endpoints answer 503 before)."""
    deadline = time.monotonic() + timeout_s
    while client.app.state.rig.loop.last_frame is None:
        if time.monotonic() > deadline:
            raise TimeoutError(f"no camera frame after {timeout_s} s")
        time.sleep(0.01)
