"""The edge: its parsing of Host and Origin headers, the session store's bound, and the security
headers on every answer, errors included."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest
from fastapi.testclient import TestClient

from app.api.deps import get_rig
from app.api.edge import SECURITY_HEADERS, BrowserGuard, host_name, origin_netloc
from app.api.security import Role, SessionStore
from app.config import Settings
from app.main import create_app
from tests.api.utils import OPERATOR_HEADERS


@pytest.mark.parametrize(
    ("header", "name"),
    [
        ("127.0.0.1:8000", "127.0.0.1"),
        ("LocalHost", "localhost"),
        ("[::1]:8000", "::1"),
        ("[::1]", "::1"),
        ("lab-pc.local:80", "lab-pc.local"),
        ("", ""),
    ],
)
def test_host_name_drops_the_port_and_brackets(header: str, name: str) -> None:
    assert host_name(header) == name


@pytest.mark.parametrize("origin", ["null", "file://", "chrome-extension://abc", "not a url"])
def test_an_opaque_or_non_web_origin_is_never_the_servers_own(origin: str) -> None:
    assert origin_netloc(origin) is None
    guard = BrowserGuard(lambda *_: None, "127.0.0.1", [], [])
    assert not guard.origin_allowed(origin, "127.0.0.1:8000")


def test_origin_is_compared_with_the_host_the_client_asked_for() -> None:
    guard = BrowserGuard(lambda *_: None, "0.0.0.0", ["lab-pc"], ["http://dash.example:8080"])
    assert guard.origin_allowed("http://lab-pc:8000", "lab-pc:8000")
    assert not guard.origin_allowed("http://lab-pc:8001", "lab-pc:8000")  # another port
    assert not guard.origin_allowed("http://localhost:8000", "127.0.0.1:8000")
    assert guard.origin_allowed("http://dash.example:8080", "lab-pc:8000")
    assert not guard.origin_allowed("http://dash.example", "lab-pc:8000")
    assert guard.host_names == {"localhost", "127.0.0.1", "::1", "lab-pc"}  # not 0.0.0.0


def test_the_session_store_drops_the_oldest_of_a_role_past_its_capacity() -> None:
    store = SessionStore(capacity={Role.OPERATOR: 1, Role.VIEWER: 2})
    operator = store.open(Role.OPERATOR)
    first, second, third = (store.open(Role.VIEWER) for _ in range(3))
    assert store.get(first.id) is None
    assert store.get(second.id) == second and store.get(third.id) == third
    assert store.get(operator.id) == operator
    assert len({first.id, second.id, third.id}) == 3 and first.csrf_token != first.id
    newer = store.open(Role.OPERATOR)
    assert store.get(operator.id) is None and store.get(newer.id) == newer


def test_a_thousand_viewer_sign_ins_leave_the_operators_session() -> None:
    store = SessionStore()
    operator = store.open(Role.OPERATOR)
    viewers = [store.open(Role.VIEWER) for _ in range(1001)]
    assert store.get(operator.id) == operator
    assert store.get(viewers[0].id) is None
    assert all(store.get(session.id) == session for session in viewers[1:])


def has_security_headers(headers: httpx.Headers) -> bool:
    return all(headers.get(name) == value for name, value in SECURITY_HEADERS.items())


def raise_an_error() -> None:
    raise RuntimeError("a bug in a route")


def test_a_500_is_json_and_carries_the_security_headers(settings: Settings) -> None:
    app = create_app(settings)
    app.dependency_overrides[get_rig] = raise_an_error
    with TestClient(app, headers=dict(OPERATOR_HEADERS), raise_server_exceptions=False) as client:
        failed = client.get("/api/rig")
    assert failed.status_code == 500 and failed.json() == {"detail": "Internal Server Error"}
    assert has_security_headers(failed.headers)


def test_every_refusal_carries_the_security_headers(settings: Settings, tmp_path: Path) -> None:
    ui = tmp_path / "ui"
    ui.mkdir()
    (ui / "index.html").write_text("<title>Gyre</title>")
    capped = {"frontend_dir": ui, "sign_in_failures_per_minute": 1, "max_body_bytes": 100}
    with TestClient(create_app(settings.model_copy(update=capped))) as client:
        client.post("/api/session", json={"token": "a guess"})
        answers = {
            400: client.get("/api/rig", headers={"Host": "evil.example"}),
            401: client.get("/api/rig"),
            403: client.get("/api/rig", headers={"Origin": "http://evil.example"}),
            404: client.get("/no-such-file.js"),
            405: client.get("/api/rig/stop", headers=OPERATOR_HEADERS),
            413: client.post("/api/session", content=b"x" * 101),
            429: client.post("/api/session", json={"token": "another guess"}),
        }
    for status, answer in answers.items():
        assert answer.status_code == status, answer.text
        assert has_security_headers(answer.headers), status
