"""GET /api/rig, e-stop, reset and stop; a driver fault puts the rig in e-stop."""

from __future__ import annotations

import threading

import anyio
import pytest
from fastapi.testclient import TestClient

from app.service.rig_service import RigService
from hardware.interfaces import DriverFault
from tests.api.utils import wait_for_mode, wait_for_revolutions, wait_for_run
from tests.waiting import PATIENCE_S

LONG_PLAN = {"schedule": "plan", "plan": "a1*5000"}


def test_status_shows_mode_stats_and_detection(client: TestClient) -> None:
    rig = client.get("/api/rig").json()
    assert rig["mode"] == "idle"
    assert rig["run_id"] is None and rig["run"] is None
    assert rig["rig"] == "sim" and rig["sim_speed"] == 200.0
    assert set(rig["stats"]["section_p99_ms"]) == {"read", "detect", "decide", "command"}
    assert rig["stats"]["ticks"] >= 0 and rig["stats"]["recorder_failures"] == 0
    assert rig["stats"]["scheduling"] == "normal"  # 200×: ticks 0.45 ms apart, too close
    assert rig["faults"] == [] and rig["estop_reason"] is None


def test_status_shows_the_current_run(client: TestClient) -> None:
    run = client.post("/api/runs/exploration", json=LONG_PLAN).json()
    rig = client.get("/api/rig").json()
    assert rig["run_id"] == run["id"] and rig["run"]["kind"] == "exploration"
    assert rig["mode"] == "exploration"
    client.post("/api/rig/stop")


def test_stop_ends_the_run_aborted(client: TestClient) -> None:
    run = client.post("/api/runs/exploration", json=LONG_PLAN).json()
    assert client.post("/api/rig/stop").status_code == 200
    ended = wait_for_run(client, run["id"])
    assert ended["status"] == "aborted" and ended["ended_at"] is not None
    assert wait_for_mode(client, "idle")["run"] is None


def test_stop_without_a_run_is_harmless(client: TestClient) -> None:
    assert client.post("/api/rig/stop").json()["mode"] == "idle"


def test_estop_aborts_the_run_and_refuses_motion_until_reset(client: TestClient) -> None:
    run = client.post("/api/runs/exploration", json=LONG_PLAN).json()
    rig = client.post("/api/rig/estop").json()
    assert rig["mode"] == "estop" and rig["estop_reason"] == "emergency stop"
    assert wait_for_run(client, run["id"])["status"] == "aborted"
    refused = client.post("/api/runs/exploration", json=LONG_PLAN)
    assert refused.status_code == 409 and "e-stop" in refused.json()["detail"]
    assert client.post("/api/rig/reset").json()["mode"] == "idle"
    assert client.post("/api/runs/exploration", json=LONG_PLAN).status_code == 201
    client.post("/api/rig/stop")


def test_reset_is_refused_while_the_drivers_are_lost(
    client: TestClient, rig: RigService, monkeypatch: pytest.MonkeyPatch
) -> None:
    def lost() -> None:
        raise DriverFault("no answer on /dev/ttyUSB0")

    client.post("/api/rig/estop")
    monkeypatch.setattr(rig.rig.servo, "reconnect", lost)
    response = client.post("/api/rig/reset")
    assert response.status_code == 409 and "ttyUSB0" in response.json()["detail"]
    assert client.get("/api/rig").json()["mode"] == "estop"


def test_a_driver_fault_estops_the_rig_and_fails_the_run(
    client: TestClient, rig: RigService, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = client.post("/api/runs/exploration", json=LONG_PLAN).json()
    wait_for_revolutions(client, run["id"], 2)

    def unplugged(targets) -> None:
        raise DriverFault("servo controller unplugged")

    monkeypatch.setattr(rig.rig.servo, "_send", unplugged)
    status = wait_for_mode(client, "estop")
    assert "servo controller unplugged" in status["estop_reason"]
    assert any("unplugged" in fault for fault in status["faults"])
    failed = wait_for_run(client, run["id"])
    assert failed["status"] == "failed" and failed["revolutions_done"] > 0
    assert client.get(f"/api/runs/{run['id']}/transitions").status_code == 200


def test_reset_outside_estop_leaves_the_drivers_alone(
    client: TestClient, rig: RigService, monkeypatch: pytest.MonkeyPatch
) -> None:
    def must_not_reconnect() -> None:
        raise AssertionError("reconnected outside e-stop")

    monkeypatch.setattr(rig.rig.servo, "reconnect", must_not_reconnect)
    assert client.post("/api/rig/reset").json()["mode"] == "idle"


def test_an_estop_answers_while_every_shared_worker_thread_is_busy(client: TestClient) -> None:
    """A viewer's downloads can hold every worker thread the routes share; not the e-stop's."""
    client.post("/api/runs/exploration", json=LONG_PLAN)
    limiter = client.portal.call(anyio.to_thread.current_default_thread_limiter)
    tokens, borrower = limiter.total_tokens, object()
    client.portal.call(lambda: setattr(limiter, "total_tokens", 1))
    client.portal.call(limiter.acquire_on_behalf_of_nowait, borrower)
    answered: list[int] = []
    pressed = threading.Thread(
        target=lambda: answered.append(client.post("/api/rig/estop").status_code), daemon=True
    )
    try:
        pressed.start()
        pressed.join(PATIENCE_S)
        assert answered == [200] and client.app.state.rig.status().mode == "estop"
    finally:
        client.portal.call(limiter.release_on_behalf_of, borrower)
        client.portal.call(lambda: setattr(limiter, "total_tokens", tokens))
        pressed.join()
