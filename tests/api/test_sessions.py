"""Sign-in: a session ends after its lifetime, and wrong tokens at sign-in are rate-limited."""

from __future__ import annotations

import itertools
import time
from concurrent.futures import ThreadPoolExecutor

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from app.api.routes import session as session_routes
from app.api.security import SESSION_COOKIE, SessionStore
from app.api.sign_in_limit import SignInLimit
from app.config import Settings
from app.main import create_app
from tests.api.utils import OPERATOR_TOKEN, VIEWER_TOKEN, ManualClock, wait_for_first_frame


def test_a_session_ends_after_its_lifetime_even_if_the_browser_keeps_the_cookie(
    settings: Settings,
) -> None:
    app = create_app(settings.model_copy(update={"session_lifetime_s": 1.0}))
    clock = ManualClock()
    app.state.sessions = SessionStore(lifetime_s=app.state.sessions.lifetime_s, clock=clock)
    with TestClient(app) as browser:
        signed_in = browser.post("/api/session", json={"token": OPERATOR_TOKEN})
        assert signed_in.status_code == 200, signed_in.text
        cookies = signed_in.headers.get_list("set-cookie")
        assert len(cookies) == 2 and all("Max-Age=1;" in cookie for cookie in cookies)
        kept = {"Cookie": f"{SESSION_COOKIE}={signed_in.cookies[SESSION_COOKIE]}"}
        assert browser.get("/api/session", headers=kept).json()["role"] == "operator"
        clock.advance(0.99)
        assert browser.get("/api/session", headers=kept).json()["role"] == "operator"
        clock.advance(0.01)
        ended = browser.get("/api/session", headers=kept)
        assert ended.status_code == 401
        assert "sign in again" in ended.json()["detail"]


def test_the_default_session_lasts_a_working_day(client: TestClient) -> None:
    signed_in = client.post("/api/session", json={"token": OPERATOR_TOKEN})
    assert f"Max-Age={12 * 3600};" in signed_in.headers["set-cookie"]


def test_wrong_tokens_at_sign_in_are_429_past_the_limit(settings: Settings) -> None:
    app = create_app(settings.model_copy(update={"sign_in_failures_per_minute": 3}))
    with TestClient(app) as browser:
        for _ in range(3):
            wrong = browser.post("/api/session", json={"token": "a guess"})
            assert wrong.status_code == 401
        limited = browser.post("/api/session", json={"token": "a guess"})
        assert limited.status_code == 429
        assert "GYRE_SIGN_IN_FAILURES_PER_MINUTE" in limited.json()["detail"]
        assert 1 <= int(limited.headers["retry-after"]) <= 60
        # The right token waits as well: else the guess that hits would get through.
        assert browser.post("/api/session", json={"token": OPERATOR_TOKEN}).status_code == 429
        # Token headers are no sign-in: the operator's programs go on.
        headers = {"Authorization": f"Bearer {OPERATOR_TOKEN}"}
        assert browser.get("/api/rig", headers=headers).status_code == 200


def test_a_client_may_sign_in_again_once_its_wrong_tokens_are_a_minute_old() -> None:
    clock = ManualClock()
    limit = SignInLimit(2, clock=clock)
    assert limit.admit("10.0.0.7") is None
    clock.advance(20.0)
    assert limit.admit("10.0.0.7") is None
    assert limit.admit("10.0.0.7") == 40  # until the first is a minute old
    assert limit.admit("10.0.0.8") is None  # per client
    clock.advance(39.5)
    assert limit.admit("10.0.0.7") == 1  # the first wrong token is 59.5 s old
    clock.advance(0.5)
    assert limit.admit("10.0.0.7") is None


def test_a_right_token_is_no_wrong_one() -> None:
    limit = SignInLimit(1, clock=ManualClock())
    for _ in range(3):
        assert limit.admit("10.0.0.7") is None
        limit.succeeded("10.0.0.7")


def test_wrong_tokens_sent_at_once_get_no_more_tries_than_the_limit(
    settings: Settings, monkeypatch
) -> None:
    """Each sign-in was checked against the limit before any was counted: twenty at once all
    had their token compared."""
    compare = session_routes.authenticate

    def slow_compare(*args):
        time.sleep(0.2)  # the others arrive meanwhile
        return compare(*args)

    monkeypatch.setattr(session_routes, "authenticate", slow_compare)
    app = create_app(settings.model_copy(update={"sign_in_failures_per_minute": 3}))
    with TestClient(app) as browser, ThreadPoolExecutor(20) as pool:
        answers = list(
            pool.map(
                lambda _: browser.post("/api/session", json={"token": "a guess"}).status_code,
                range(20),
            )
        )
    assert sorted(answers) == [401] * 3 + [429] * 17


def test_an_unpaired_surrogate_in_the_token_is_422_naming_it(client: TestClient) -> None:
    """JSON may escape half a UTF-16 pair ("\\ud800"), which no text encoding can write: the
    422 that echoes it must still be written (it was a 500 in plain text)."""
    for token in ('"\\ud800"', '"\\udfff' + "x" * 2000 + '"'):
        answer = client.post(
            "/api/session",
            content=f'{{"token": {token}}}',
            headers={"Content-Type": "application/json"},
        )
        assert answer.status_code == 422, answer.text
        assert [item["loc"] for item in answer.json()["detail"]] == [["body", "token"]]


def test_signing_out_ends_the_sessions_live_socket_and_camera_stream(settings: Settings) -> None:
    with TestClient(create_app(settings)) as browser:
        signed_in = browser.post("/api/session", json={"token": VIEWER_TOKEN})
        csrf = {"X-CSRF-Token": signed_in.json()["csrf_token"]}
        wait_for_first_frame(browser)
        with (
            browser.websocket_connect("/api/live") as websocket,
            browser.stream("GET", "/api/camera.mjpg") as stream,
        ):
            # A socket that joins between a frame and its revolution's message gets that first.
            kinds = (websocket.receive_json()["type"] for _ in range(20))
            assert "frame" in kinds
            frames = stream.iter_bytes()
            assert next(frames).startswith(b"--frame")
            assert browser.delete("/api/session", headers=csrf).status_code == 204
            with pytest.raises(WebSocketDisconnect) as closed:
                for _ in range(1000):  # a few seconds of frames: the socket was kept
                    websocket.receive_json()
            assert closed.value.code == 1008
            assert closed.value.reason == "the session has ended; sign in again"
            assert len(list(itertools.islice(frames, 1000))) < 1000  # the stream ended
        assert browser.get("/api/rig").status_code == 401  # and the cookie is gone
