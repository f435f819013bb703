"""Helpers for API tests: authenticated clients, start runs and wait for them to end."""

from __future__ import annotations

import threading
from collections.abc import Callable
from types import MappingProxyType

from fastapi import FastAPI
from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from app.storage.models import Run, TransitionRow
from hardware.interfaces import Camera, Frame
from tests.waiting import wait_until

OPERATOR_TOKEN = "operator-token-of-the-tests"
VIEWER_TOKEN = "viewer-token-of-the-tests"
# Read-only: Starlette's TestClient adds its User-Agent, and its websocket_connect its handshake
# headers, to the dict it is given; a later client sent with that dict then sent two
# Sec-WebSocket-Keys (HTTP 400). Give those a copy, `dict(OPERATOR_HEADERS)`; httpx and
# websockets read any mapping.
OPERATOR_HEADERS = MappingProxyType({"Authorization": f"Bearer {OPERATOR_TOKEN}"})
VIEWER_HEADERS = MappingProxyType({"Authorization": f"Bearer {VIEWER_TOKEN}"})
# Settings fields for a test server: known tokens, and TestClient's Host ("testserver") allowed.
TEST_ACCESS = {
    "token": OPERATOR_TOKEN,
    "viewer_token": VIEWER_TOKEN,
    "allowed_hosts": ["testserver"],
}


class CameraGate(Camera):
    """Passes the loop's camera through; while shut, the loop waits at its next frame. The
    simulated rig moves with the frames, so its time stands still meanwhile, however long the
    test takes to send its next command."""

    def __init__(self, camera: Camera) -> None:
        self.camera = camera
        self.waiting = threading.Event()  # the loop waits at the shut gate
        self._open = threading.Event()
        self._open.set()

    def shut(self) -> None:
        self._open.clear()

    def open(self) -> None:
        self._open.set()

    def read_latest(self) -> Frame:
        if not self._open.is_set():
            self.waiting.set()
            self._open.wait()
            self.waiting.clear()
        return self.camera.read_latest()


def gate_camera(client: TestClient) -> CameraGate:
    """Put a gate between the app's loop and its camera."""
    loop = client.app.state.rig.loop
    loop.camera = gate = CameraGate(loop.camera)
    return gate


class ManualClock:
    """A monotonic clock that moves only when the test says: lifetimes without sleeping."""

    def __init__(self) -> None:
        self.now_s = 1000.0

    def __call__(self) -> float:
        return self.now_s

    def advance(self, seconds: float) -> None:
        self.now_s += seconds


def operator_client(app: FastAPI) -> TestClient:
    """A TestClient sending the operator token with every request and WebSocket handshake."""
    return TestClient(app, headers=dict(OPERATOR_HEADERS))


def getter(client: TestClient, path: str) -> Callable[[], dict]:
    return lambda: client.get(path).json()


def wait_for_end(client: TestClient, path: str) -> dict:
    """Poll a run or a fit job until it is no longer running; return it."""
    return wait_until(getter(client, path), lambda it: it["status"] != "running", f"{path} to end")


def wait_for_run(client: TestClient, run_id: int) -> dict:
    return wait_for_end(client, f"/api/runs/{run_id}")


def wait_for_job(client: TestClient, job_id: int) -> dict:
    return wait_for_end(client, f"/api/models/jobs/{job_id}")


def wait_for_revolutions(client: TestClient, run_id: int, revolutions: int) -> dict:
    """Poll the run until that many of its revolutions are recorded; return it."""
    return wait_until(
        getter(client, f"/api/runs/{run_id}"),
        lambda run: run["revolutions_done"] >= revolutions,
        f"run {run_id} to record {revolutions} revolutions",
    )


def wait_for_mode(client: TestClient, mode: str) -> dict:
    return wait_until(getter(client, "/api/rig"), lambda rig: rig["mode"] == mode, f"mode {mode}")


def explore(client: TestClient, plan: str = "a1*20,a0*15") -> dict:
    """Run an explicit plan to its end and return the finished run."""
    response = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": plan})
    assert response.status_code == 201, response.text
    return wait_for_run(client, response.json()["id"])


def error_fields(response) -> list[str]:
    """The body fields named by a 422's validation errors."""
    return [str(item["loc"][-1]) for item in response.json()["detail"]]


def wait_for_first_frame(client: TestClient) -> None:
    """Wait until the loop has read a frame (the camera endpoints answer 503 before)."""
    loop = client.app.state.rig.loop
    wait_until(lambda: loop.last_frame is not None, what="a camera frame")


def add_run_without_richer_features(session: Session) -> Run:
    """An exploration recorded before the richer features (30 transitions of H̄ and std H only)."""
    run = Run(
        kind="exploration",
        status="completed",
        params={},
        revolutions_done=30,
        feature_names=["h_bar", "h_std"],
    )
    session.add(run)
    session.flush()
    h_bars = [3.0 + (i % 10) * 2.5 for i in range(31)]
    session.add_all(
        TransitionRow(
            run_id=run.id,
            index=i,
            action="a1" if i % 10 < 6 else "a0",
            cost=5.0 if i % 10 < 6 else 0.0,
            start_h_bar=h_bars[i],
            h_bar=h_bars[i + 1],
            start_features=[h_bars[i], 0.1 * i],
            features=[h_bars[i + 1], 0.1 * (i + 1)],
            valid=True,
        )
        for i in range(30)
    )
    return run
