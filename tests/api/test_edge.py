"""The edge's parsing of Host and Origin headers, and the session store's bound."""

from __future__ import annotations

import pytest

from app.api.edge import BrowserGuard, host_name, origin_netloc
from app.api.security import Role, SessionStore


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


def test_the_session_store_drops_the_oldest_past_its_capacity() -> None:
    store = SessionStore(capacity=2)
    first, second, third = (store.open(Role.VIEWER) for _ in range(3))
    assert store.get(first.id) is None
    assert store.get(second.id) == second and store.get(third.id) == third
    assert len({first.id, second.id, third.id}) == 3 and first.csrf_token != first.id


def test_the_server_keeps_at_most_1000_sessions() -> None:
    store = SessionStore()
    sessions = [store.open(Role.OPERATOR) for _ in range(1001)]
    assert store.get(sessions[0].id) is None
    assert all(store.get(session.id) == session for session in sessions[1:])
