"""The whole workflow against a uvicorn process: explore, fit, activate, evaluate; the live stream.

Runs on SQLite, and on PostgreSQL when GYRE_TEST_POSTGRES_URL is set (see .ci/postgres.sh).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest
from websockets.sync.client import connect

from app.storage.migrate import alembic_config
from tests.service.server import Server, running_server, wait_for_run

pytestmark = pytest.mark.slow

SIM_SPEED = 100.0
EVALUATION_REVOLUTIONS = 200
RATE_WINDOW_S = 2.0
POSTGRES_URL = os.environ.get("GYRE_TEST_POSTGRES_URL")


def count_frames(server: Server, window_s: float) -> tuple[int, int]:
    """(frame messages received, loop ticks) over the same window of wall time."""
    received = 0
    with connect(server.ws_url, additional_headers=server.ws_headers) as websocket:
        websocket.recv(timeout=10)
        ticks_before = server.http.get("/api/rig").json()["stats"]["ticks"]
        end = time.monotonic() + window_s
        while time.monotonic() < end:
            received += json.loads(websocket.recv(timeout=10))["type"] == "frame"
        ticks_after = server.http.get("/api/rig").json()["stats"]["ticks"]
    return received, ticks_after - ticks_before


def read_mjpeg_part(server: Server) -> bytes:
    with server.http.stream("GET", "/api/camera.mjpg") as response:
        assert response.headers["content-type"].startswith("multipart/x-mixed-replace")
        data = b""
        for chunk in response.iter_bytes():
            data += chunk
            if b"\xff\xd9" in data:
                return data
    raise AssertionError("the MJPEG stream ended before one frame")


def run_workflow(server: Server) -> None:
    exploration = server.http.post("/api/runs/exploration", json={"schedule": "paper"})
    assert exploration.status_code == 201, exploration.text
    received, ticks = count_frames(server, RATE_WINDOW_S)
    assert ticks > 100 and received >= 0.9 * ticks, (received, ticks)
    part = read_mjpeg_part(server)
    assert b"--frame" in part and b"\xff\xd8" in part

    explored = wait_for_run(server, exploration.json()["id"])
    assert explored["status"] == "completed" and explored["revolutions_done"] == 530
    response = server.http.post("/api/models", json={"run_ids": [explored["id"]], "alpha": 1.0})
    assert response.status_code == 201, response.text
    model = response.json()
    policy = server.http.post("/api/policies", json={"kind": "model", "model_id": model["id"]})
    activated = server.http.post(f"/api/policies/{policy.json()['id']}/activate").json()
    assert activated["active"]
    assert server.http.get("/api/rig").json()["active_policy_id"] == activated["id"]

    body = {"policy_id": activated["id"], "revolutions": EVALUATION_REVOLUTIONS, "alpha": 1.0}
    evaluation = wait_for_run(
        server, server.http.post("/api/runs/evaluation", json=body).json()["id"]
    )
    assert evaluation["status"] == "completed"
    assert evaluation["revolutions_done"] == EVALUATION_REVOLUTIONS
    error = abs(evaluation["r_bar"] - model["r_hat"]) / abs(model["r_hat"])
    print(
        f"θ = {model['theta']} (inf: {model['theta_is_infinite']}), R̂ = {model['r_hat']:.3f}, "
        f"R̄ = {evaluation['r_bar']:.3f} (H̄ {evaluation['h_bar']:.3f}, "
        f"C̄ {evaluation['c_bar']:.3f}), error {100 * error:.2f} %"
    )
    assert error <= 0.05


def test_workflow_on_sqlite(tmp_path: Path) -> None:
    with running_server(f"sqlite:///{tmp_path / 'gyre.db'}", SIM_SPEED, tmp_path / "log") as server:
        run_workflow(server)


@pytest.fixture
def postgres_url() -> str:
    if not POSTGRES_URL:
        pytest.skip("GYRE_TEST_POSTGRES_URL is not set: no PostgreSQL server (see .ci/postgres.sh)")
    from alembic import command

    command.downgrade(alembic_config(POSTGRES_URL), "base")
    return POSTGRES_URL


def test_migrations_on_postgres(postgres_url: str) -> None:
    from alembic import command
    from sqlalchemy import create_engine, inspect

    command.upgrade(alembic_config(postgres_url), "head")
    engine = create_engine(postgres_url)
    assert {"runs", "frames", "transitions", "models", "policies"} <= set(
        inspect(engine).get_table_names()
    )
    engine.dispose()
    command.downgrade(alembic_config(postgres_url), "base")


def test_workflow_on_postgres(postgres_url: str, tmp_path: Path) -> None:
    with running_server(postgres_url, SIM_SPEED, tmp_path / "log") as server:
        run_workflow(server)
