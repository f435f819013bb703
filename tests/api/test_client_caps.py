"""Capped clients: past the cap the MJPEG stream answers 429, the WebSocket closes with 1013; the
operator's share of each cap is the operator's alone."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from app.api.client_slots import ClientSlots
from app.config import Settings
from app.main import create_app
from tests.api.utils import (
    OPERATOR_HEADERS,
    VIEWER_HEADERS,
    operator_client,
    wait_for_first_frame,
)
from tests.waiting import wait_until

STREAMED = {"frame", "revolution"}  # what a streaming socket receives first


@pytest.fixture
def capped(settings: Settings) -> Iterator[TestClient]:
    """The operator's client of a server capped at 2 live clients and 1 camera stream."""
    capped = {"max_live_clients": 2, "max_mjpeg_clients": 1, "operator_reserved_clients": 0}
    with operator_client(create_app(settings.model_copy(update=capped))) as client:
        yield client


@pytest.fixture
def reserved(settings: Settings) -> Iterator[TestClient]:
    """A client without credentials of a server capped at 3 live clients and 2 camera streams,
    one of each the operator's."""
    capped = {"max_live_clients": 3, "max_mjpeg_clients": 2, "operator_reserved_clients": 1}
    with TestClient(create_app(settings.model_copy(update=capped))) as client:
        yield client


def wait_for_free(slots: ClientSlots, in_use: int) -> None:
    wait_until(lambda: slots.in_use <= in_use, what=f"{in_use} slots held")


def test_the_websocket_past_the_cap_is_closed_with_1013_and_the_reason(capped: TestClient) -> None:
    slots = capped.app.state.live_slots
    with capped.websocket_connect("/api/live") as first, capped.websocket_connect("/api/live"):
        assert first.receive_json()["type"] in STREAMED  # a revolution may come first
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
        assert again.receive_json()["type"] in STREAMED  # a revolution may come first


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


def test_the_caps_default_to_a_classroom_128_live_clients_and_32_camera_streams() -> None:
    defaults = Settings()
    assert (defaults.max_live_clients, defaults.max_mjpeg_clients) == (128, 32)


def test_viewers_cannot_take_the_operators_live_slot(reserved: TestClient) -> None:
    with (
        reserved.websocket_connect("/api/live", headers=dict(VIEWER_HEADERS)) as first,
        reserved.websocket_connect("/api/live", headers=dict(VIEWER_HEADERS)),
    ):
        assert first.receive_json()["type"] in STREAMED  # a revolution may come first
        with (
            reserved.websocket_connect("/api/live", headers=dict(VIEWER_HEADERS)) as third,
            pytest.raises(WebSocketDisconnect) as closed,
        ):
            third.receive_json()
        assert closed.value.code == 1013
        assert closed.value.reason == (
            "too many live clients: at most 2 viewers at once (GYRE_MAX_LIVE_CLIENTS, of which "
            "GYRE_OPERATOR_RESERVED_CLIENTS are the operator's)"
        )
        with reserved.websocket_connect("/api/live", headers=dict(OPERATOR_HEADERS)) as operator:
            assert operator.receive_json()["type"] in STREAMED  # a revolution may come first


def test_viewers_cannot_take_the_operators_camera_stream(reserved: TestClient) -> None:
    wait_for_first_frame(reserved)
    with reserved.stream("GET", "/api/camera.mjpg", headers=VIEWER_HEADERS) as stream:
        assert next(stream.iter_bytes()).startswith(b"--frame")
        with reserved.stream("GET", "/api/camera.mjpg", headers=VIEWER_HEADERS) as refused:
            assert refused.status_code == 429  # a stream: a 200 would never end
            assert "at most 1 viewers" in refused.read().decode()
        with reserved.stream("GET", "/api/camera.mjpg", headers=OPERATOR_HEADERS) as operator:
            assert operator.status_code == 200


def test_the_operators_share_cannot_leave_viewers_without_a_slot() -> None:
    with pytest.raises(ValueError, match="viewers need a slot"):
        Settings(max_mjpeg_clients=16, operator_reserved_clients=16)
