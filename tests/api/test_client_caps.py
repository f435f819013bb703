"""Capped clients: past the cap the MJPEG stream answers 429, the WebSocket closes with 1013."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from app.api.client_slots import ClientSlots
from app.config import Settings
from app.main import create_app
from tests.api.utils import operator_client, wait_for_first_frame
from tests.waiting import wait_until


@pytest.fixture
def capped(settings: Settings) -> Iterator[TestClient]:
    capped = settings.model_copy(update={"max_live_clients": 2, "max_mjpeg_clients": 1})
    with operator_client(create_app(capped)) as client:
        yield client


def wait_for_free(slots: ClientSlots, in_use: int) -> None:
    wait_until(lambda: slots.in_use <= in_use, what=f"{in_use} slots held")


def test_the_websocket_past_the_cap_is_closed_with_1013_and_the_reason(capped: TestClient) -> None:
    slots = capped.app.state.live_slots
    with capped.websocket_connect("/api/live") as first, capped.websocket_connect("/api/live"):
        assert first.receive_json()["type"] == "frame"
        with (
            capped.websocket_connect("/api/live") as third,
            pytest.raises(WebSocketDisconnect) as closed,
        ):
            third.receive_json()
        assert closed.value.code == 1013
        assert closed.value.reason == (
            "too many live clients: at most 2 at once (GYRE_MAX_LIVE_CLIENTS)"
        )
        assert slots.in_use == 2
    wait_for_free(slots, 0)
    with capped.websocket_connect("/api/live") as again:
        assert again.receive_json()["type"] == "frame"


def test_the_mjpeg_stream_past_the_cap_is_429_with_the_reason(capped: TestClient) -> None:
    wait_for_first_frame(capped)
    slots = capped.app.state.mjpeg_slots
    with capped.stream("GET", "/api/camera.mjpg") as stream:
        assert next(stream.iter_bytes()).startswith(b"--frame")
        refused = capped.get("/api/camera.mjpg")
        assert refused.status_code == 429
        assert refused.json() == {
            "detail": "too many camera streams: at most 1 at once (GYRE_MAX_MJPEG_CLIENTS)"
        }
        assert capped.get("/api/camera.jpg").status_code == 200  # single frames are not capped
    wait_for_free(slots, 0)
    with capped.stream("GET", "/api/camera.mjpg") as stream:
        assert stream.status_code == 200


def test_the_caps_default_to_64_live_clients_and_16_camera_streams() -> None:
    defaults = Settings()
    assert (defaults.max_live_clients, defaults.max_mjpeg_clients) == (64, 16)
