"""Access control over a real uvicorn: tokens, roles, the session cookie and CSRF, Host, Origin.

The routes are taken from the app's route table, so a route added later is covered as well.
"""

from __future__ import annotations

import contextlib
import os
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import uvicorn
from fastapi.routing import iter_route_contexts
from typer.testing import CliRunner
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from app.api.security import VIEWER_MAY_CALL_KEY
from app.cli import cli
from app.config import Settings
from app.main import create_app
from tests.api.utils import OPERATOR_HEADERS, OPERATOR_TOKEN, VIEWER_TOKEN
from tests.service.server import Server, free_port, running_server
from tests.waiting import PATIENCE_S, wait_until

SIM_SPEED = 20.0
FOREIGN_ORIGIN = "http://localhost:9999"  # another port of the same host: the same site
STATE_CHANGING = {"POST", "PUT", "PATCH", "DELETE"}
QUIET = {"GYRE_FIT_WARM_UP": "false"}  # no fits here: no worker process competing for the CPU
STARTUP_TIMEOUT_S = 180.0  # gyre serve imports MuJoCo and migrates first, on a shared machine


def route_table(docs: bool = False) -> list[tuple[str, str, dict]]:
    """(method, path with every path parameter 1, openapi_extra) of each route of the app."""
    app = create_app(Settings(token=OPERATOR_TOKEN, frontend_dir=Path("no-frontend"), docs=docs))
    routes = []
    for context in iter_route_contexts(app.routes):
        path = re.sub(r"\{[^}]+\}", "1", context.path)
        extra = getattr(context.original_route, "openapi_extra", None) or {}
        for method in sorted(context.methods or {"WEBSOCKET"}):
            routes.append((method, path, extra))
    return routes


ROUTES = route_table()
API_ROUTES = [(method, path) for method, path, _ in ROUTES if path.startswith("/api/")]
SIGN_IN = ("POST", "/api/session")
# State-changing routes a viewer may call, as the routes declare it in their OpenAPI extra.
VIEWER_CALLS = {
    (method, path) for method, path, extra in ROUTES if extra.get(VIEWER_MAY_CALL_KEY, False)
}


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    directory = tmp_path_factory.mktemp("access")
    ui = directory / "ui"
    ui.mkdir()
    (ui / "index.html").write_text("<title>Gyre</title>")
    env = {"GYRE_FRONTEND_DIR": str(ui)}
    with running_server(
        f"sqlite:///{directory / 'gyre.db'}", SIM_SPEED, directory / "log", env
    ) as s:
        yield s


@pytest.fixture(autouse=True)
def idle_rig(request: pytest.FixtureRequest) -> None:
    """Tests on the shared server start with the rig out of e-stop (one test presses it)."""
    if "server" in request.fixturenames:
        server: Server = request.getfixturevalue("server")
        assert server.http.post("/api/rig/reset").json()["mode"] == "idle"


def anonymous(server: Server) -> httpx.Client:
    return httpx.Client(base_url=server.url, timeout=PATIENCE_S)


def sign_in(server: Server, token: str) -> tuple[httpx.Client, str]:
    """A client holding a session cookie (and no token), and the session's CSRF token."""
    client = anonymous(server)
    response = client.post("/api/session", json={"token": token})
    assert response.status_code == 200, response.text
    return client, response.json()["csrf_token"]


def test_the_route_table_is_what_the_tests_walk() -> None:
    outside_api = {path for _, path, _ in ROUTES if not path.startswith("/api/")}
    assert outside_api == {"/openapi.json"}  # the documentation pages only with --docs
    with_docs = {path for _, path, _ in route_table(docs=True) if not path.startswith("/api/")}
    assert with_docs == {"/openapi.json", "/docs", "/redoc", "/docs/assets/1"}
    assert ("WEBSOCKET", "/api/live") in API_ROUTES and ("POST", "/api/rig/estop") in API_ROUTES
    assert len(API_ROUTES) > 20


def test_without_credentials_every_api_route_is_401(server: Server) -> None:
    with anonymous(server) as client:
        for method, path in API_ROUTES:
            if (method, path) == SIGN_IN:  # the way in: without a valid token it is 401 too
                response = client.post(path, json={"token": "not-the-token"})
            elif method == "WEBSOCKET":
                with pytest.raises(InvalidStatus) as refused:
                    connect(server.url.replace("http", "ws") + path, open_timeout=PATIENCE_S)
                assert refused.value.response.status_code == 401, path
                continue
            else:
                response = client.request(method, path)
            assert response.status_code == 401, f"{method} {path}: {response.text}"
            assert "detail" in response.json()
        assert client.get("/").status_code == 200  # the UI loads, and asks for the token
        assert "Gyre" in client.get("/").text


def test_with_the_ui_served_an_api_path_keeps_its_own_answers(server: Server) -> None:
    """The UI's files at / take no /api path: a method the path lacks is 405, naming the
    methods it has, and an unknown API path is the API's 404."""
    wrong_method = server.http.get("/api/rig/stop")
    assert wrong_method.status_code == 405 and wrong_method.headers["allow"] == "POST"
    unknown = server.http.get("/api/no-such-thing")
    assert unknown.status_code == 404 and unknown.json() == {"detail": "Not Found"}
    assert "Gyre" in server.http.get("/").text


def test_a_wrong_token_is_401_in_every_header(server: Server) -> None:
    with anonymous(server) as client:
        for headers in (
            {"Authorization": "Bearer not-the-token"},
            {"X-Api-Key": "not-the-token"},
            {"Cookie": "gyre_session=not-a-session"},
        ):
            assert client.get("/api/rig", headers=headers).status_code == 401, headers
        assert client.get("/api/rig", headers={"X-Api-Key": OPERATOR_TOKEN}).status_code == 200


def test_a_viewer_may_only_read_watch_and_stop(server: Server) -> None:
    assert {SIGN_IN, ("POST", "/api/rig/estop"), ("DELETE", "/api/session")} >= VIEWER_CALLS
    assert ("POST", "/api/rig/estop") in VIEWER_CALLS
    credentials = {"Authorization": f"Bearer {VIEWER_TOKEN}"}
    viewer = anonymous(server)
    viewer.headers.update(credentials)
    with viewer:
        assert viewer.get("/api/session").json() == {"role": "viewer", "csrf_token": None}
        with connect(server.ws_url, additional_headers=credentials) as websocket:
            assert '"type"' in websocket.recv(timeout=PATIENCE_S)
        stopped = viewer.post("/api/rig/estop")
        assert stopped.status_code == 200 and stopped.json()["mode"] == "estop"
        refused = [
            (method, path)
            for method, path in API_ROUTES
            if method in STATE_CHANGING and (method, path) not in VIEWER_CALLS | {SIGN_IN}
        ]
        assert ("POST", "/api/rig/reset") in refused
        for method, path in refused:
            response = viewer.request(method, path)
            assert response.status_code == 403, f"{method} {path}: {response.text}"
        for method, path in API_ROUTES:
            if method == "GET" and not path.startswith("/api/camera.mjpg"):
                assert viewer.get(path).status_code not in (401, 403), path
        rig = viewer.get("/api/rig").json()
        assert rig["mode"] == "estop" and rig["run"] is None  # the reset did nothing, no run began


def test_a_cookie_changes_state_only_with_the_csrf_token_and_the_own_origin(
    server: Server,
) -> None:
    client, csrf = sign_in(server, OPERATOR_TOKEN)
    with contextlib.closing(client):
        assert "gyre_session" in client.cookies and client.cookies["gyre_csrf"] == csrf
        assert client.get("/api/session").json() == {"role": "operator", "csrf_token": csrf}
        assert client.post("/api/rig/estop").status_code == 403
        assert client.post("/api/rig/estop", headers={"X-CSRF-Token": "guess"}).status_code == 403
        cross_site = client.post(
            "/api/rig/estop", headers={"X-CSRF-Token": csrf, "Origin": FOREIGN_ORIGIN}
        )
        assert cross_site.status_code == 403
        assert client.get("/api/rig").json()["mode"] != "estop"  # none of them stopped it
        own = client.post("/api/rig/estop", headers={"X-CSRF-Token": csrf, "Origin": server.url})
        assert own.status_code == 200 and own.json()["mode"] == "estop"
        assert client.post("/api/rig/reset", headers={"X-CSRF-Token": csrf}).status_code == 200
        session = client.cookies["gyre_session"]
        assert client.delete("/api/session", headers={"X-CSRF-Token": csrf}).status_code == 204
        assert "gyre_session" not in client.cookies
        ended = client.get("/api/rig", headers={"Cookie": f"gyre_session={session}"})
        assert ended.status_code == 401


def test_the_session_cookies_are_httponly_and_samesite_strict(server: Server) -> None:
    with anonymous(server) as client:
        response = client.post("/api/session", json={"token": OPERATOR_TOKEN})
        cookies = {
            cookie.split("=", 1)[0]: cookie.lower()
            for cookie in response.headers.get_list("set-cookie")
        }
        assert set(cookies) == {"gyre_session", "gyre_csrf"}
        assert "httponly" in cookies["gyre_session"] and "httponly" not in cookies["gyre_csrf"]
        assert all(
            "samesite=strict" in cookie and "path=/" in cookie for cookie in cookies.values()
        )
        assert client.post("/api/session", json={"token": "wrong"}).status_code == 401
        viewer = client.post("/api/session", json={"token": VIEWER_TOKEN}).json()
        assert viewer["role"] == "viewer"


def test_a_foreign_host_is_400(server: Server) -> None:
    for host in ("evil.example", "evil.example:80", "127.0.0.1.evil.example"):
        response = server.http.get("/api/rig", headers={"Host": host})
        assert response.status_code == 400 and host in response.json()["detail"]
    with anonymous(server) as client:
        assert client.get("/", headers={"Host": "evil.example"}).status_code == 400
    port = server.url.rsplit(":", 1)[1]
    for host in (f"localhost:{port}", f"[::1]:{port}", f"127.0.0.1:{port}"):
        assert server.http.get("/api/rig", headers={"Host": host}).status_code == 200


def test_no_other_page_may_frame_the_ui_or_read_its_address(server: Server) -> None:
    with anonymous(server) as client:
        for response in (
            client.get("/"),
            client.get("/api/rig"),
            client.get("/", headers={"Host": "evil.example"}),
        ):
            assert response.headers["x-frame-options"] == "DENY"
            assert response.headers["content-security-policy"] == "frame-ancestors 'none'"
            assert response.headers["referrer-policy"] == "same-origin"


def test_a_websocket_from_a_foreign_origin_is_refused(server: Server) -> None:
    with pytest.raises(InvalidStatus) as refused:
        connect(server.ws_url, origin=FOREIGN_ORIGIN, additional_headers=server.ws_headers)
    assert refused.value.response.status_code == 403
    client, _ = sign_in(server, OPERATOR_TOKEN)
    cookie = f"gyre_session={client.cookies['gyre_session']}"
    client.close()
    with connect(server.ws_url, origin=server.url, additional_headers={"Cookie": cookie}) as ws:
        assert '"type"' in ws.recv(timeout=PATIENCE_S)


@pytest.mark.slow  # a server of its own
def test_no_cors_unless_an_origin_is_opted_in(server: Server, tmp_path: Path) -> None:
    preflight = {"Origin": "http://dash.example", "Access-Control-Request-Method": "POST"}
    assert server.http.options("/api/rig/estop", headers=preflight).status_code == 403
    env = {"GYRE_CORS_ORIGINS": "http://dash.example", "GYRE_ALLOWED_HOSTS": "gyre.lab"}
    with running_server(f"sqlite:///{tmp_path / 'gyre.db'}", SIM_SPEED, tmp_path / "log", env) as s:
        answer = s.http.options("/api/rig/estop", headers=preflight)
        assert answer.status_code == 200
        assert answer.headers["access-control-allow-origin"] == "http://dash.example"
        read = s.http.get("/api/rig", headers={"Origin": "http://dash.example"})
        assert read.headers["access-control-allow-origin"] == "http://dash.example"
        assert s.http.get("/api/rig", headers={"Origin": FOREIGN_ORIGIN}).status_code == 403
        assert s.http.get("/api/rig", headers={"Host": "gyre.lab:8000"}).status_code == 200


@pytest.mark.slow  # a server of its own
def test_no_auth_on_loopback_warns_and_still_checks_origins(tmp_path: Path) -> None:
    env = {"GYRE_NO_AUTH": "true", "GYRE_TOKEN": None, "GYRE_VIEWER_TOKEN": None}
    log = tmp_path / "log"
    with running_server(f"sqlite:///{tmp_path / 'gyre.db'}", SIM_SPEED, log, env) as s:
        with anonymous(s) as client:
            assert client.post("/api/rig/estop").json()["mode"] == "estop"
            cross_site = client.post("/api/rig/reset", headers={"Origin": FOREIGN_ORIGIN})
            assert cross_site.status_code == 403
            assert client.get("/api/rig").json()["mode"] == "estop"
        assert "WARNING: --no-auth" in log.read_text()


def test_the_access_flags_reach_the_server(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    started, options = [], []
    monkeypatch.setattr(
        uvicorn, "run", lambda app, **given: (started.append(app), options.append(given))
    )
    flags = [
        "--token",
        "op-token",
        "--viewer-token",
        "view-token",
        "--db",
        f"sqlite:///{tmp_path}/x",
    ]
    flags += ["--allowed-host", "lab-pc", "--allowed-host", "lab-pc.local"]
    flags += ["--cors-origin", "http://dash.example"]
    flags += ["--behind-proxy", "10.0.0.2", "--behind-proxy", "fd00::/64", "--docs"]
    result = CliRunner().invoke(cli, ["serve", *flags])
    assert result.exit_code == 0, result.output
    settings = started[0].state.settings
    assert settings.token.get_secret_value() == "op-token"
    assert settings.viewer_token.get_secret_value() == "view-token"
    assert settings.allowed_hosts == ["lab-pc", "lab-pc.local"]
    assert settings.cors_origins == ["http://dash.example"]
    assert settings.docs and settings.behind_proxy == ["10.0.0.2", "fd00::/64"]
    assert options[0]["proxy_headers"] and options[0]["forwarded_allow_ips"] == [
        "10.0.0.2",
        "fd00::/64",
    ]
    assert options[0]["ws_max_size"] == settings.max_body_bytes
    assert not started[0].state.token_generated


def test_a_proxy_is_named_by_its_address(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(uvicorn, "run", lambda *args, **kwargs: pytest.fail("it started"))
    result = CliRunner().invoke(cli, ["serve", "--token", "t", "--behind-proxy", "proxy.lab"])
    text = " ".join(result.output.replace("│", " ").split())
    assert result.exit_code != 0 and "'proxy.lab' is not an IP address or network" in text
    assert "Traceback" not in result.output


def gyre_serve(*args: str, env: dict[str, str], output: Path) -> subprocess.Popen:
    command = [sys.executable, "-m", "app.cli", "serve", *args]
    with output.open("wb") as log:
        return subprocess.Popen(command, env=env, stdout=log, stderr=subprocess.STDOUT)


def serve_env(tmp_path: Path) -> dict[str, str]:
    env = {
        name: value
        for name, value in os.environ.items()
        if name not in {"GYRE_TOKEN", "GYRE_VIEWER_TOKEN", "GYRE_NO_AUTH"}
    }
    return env | QUIET | {"GYRE_FRONTEND_DIR": str(tmp_path / "none"), "GYRE_SIM_SPEED": "20"}


def test_no_auth_on_a_network_address_refuses_to_start(monkeypatch: pytest.MonkeyPatch) -> None:
    started = []
    monkeypatch.setattr(uvicorn, "run", lambda *args, **kwargs: started.append(args))
    for name in ("GYRE_TOKEN", "GYRE_VIEWER_TOKEN", "GYRE_NO_AUTH"):
        monkeypatch.delenv(name, raising=False)
    result = CliRunner().invoke(cli, ["serve", "--host", "0.0.0.0", "--no-auth"])
    assert result.exit_code != 0 and not started
    text = " ".join(result.output.replace("│", " ").split())
    assert "--no-auth is for loopback only" in text and "'0.0.0.0'" in text


@pytest.mark.slow  # a server of its own
def test_a_generated_token_is_printed_once_in_the_ready_url(tmp_path: Path) -> None:
    port = free_port()
    output = tmp_path / "out"
    db = f"sqlite:///{tmp_path / 'gyre.db'}"
    process = gyre_serve("--port", str(port), "--db", db, env=serve_env(tmp_path), output=output)
    try:
        pattern = re.compile(rf"http://127\.0\.0\.1:{port}/\?token=([A-Za-z0-9_-]{{32,}})")

        def ready_url() -> re.Match[str] | None:
            assert process.poll() is None, output.read_text()
            return pattern.search(output.read_text())

        token = wait_until(ready_url, what="the ready URL", interval_s=0.2).group(1)
        url = f"http://127.0.0.1:{port}"
        assert httpx.get(f"{url}/api/rig").status_code == 401
        assert httpx.get(f"{url}/api/rig", headers={"X-Api-Key": token}).status_code == 200
        signed_in = httpx.post(f"{url}/api/session", json={"token": token})
        assert signed_in.json()["role"] == "operator"
        httpx.get(f"{url}/?token={token}")  # how the UI is opened: the access log must not keep it
    finally:
        process.terminate()
        process.wait(timeout=30)
    assert output.read_text().count(token) == 1


def percent_encoded(text: str) -> str:
    """Every byte as %XX: what a client may send for the same characters."""
    return "".join(f"%{byte:02X}" for byte in text.encode())


@contextlib.contextmanager
def gyre_served(directory: Path, *flags: str, env: dict[str, str] | None = None) -> Iterator[str]:
    """`gyre serve` with the tests' tokens on a free port, its whole output (stdout and stderr)
    in `directory / "out"`; yields its URL."""
    port = free_port()
    db = f"sqlite:///{directory / 'gyre.db'}"
    environment = serve_env(directory) | {"GYRE_TOKEN": OPERATOR_TOKEN}
    environment |= {"GYRE_VIEWER_TOKEN": VIEWER_TOKEN} | (env or {})
    output = directory / "out"
    process = gyre_serve("--port", str(port), "--db", db, *flags, env=environment, output=output)
    url = f"http://127.0.0.1:{port}"

    def answers() -> bool:
        assert process.poll() is None, output.read_text()
        with contextlib.suppress(httpx.TransportError):
            return httpx.get(f"{url}/api/rig", headers=OPERATOR_HEADERS).status_code == 200
        return False

    try:
        wait_until(answers, what="gyre serve to answer", timeout_s=STARTUP_TIMEOUT_S)
        yield url
    finally:
        process.terminate()
        process.wait(timeout=30)


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Path]]:
    """`gyre serve --docs` as deployed (no flag about proxies), and the file of its output."""
    directory = tmp_path_factory.mktemp("served")
    with gyre_served(directory, "--docs") as url:
        yield url, directory / "out"


@pytest.mark.timeout(400)  # gyre serve's start on a loaded machine, then every route
def test_no_token_reaches_the_log_whichever_route_and_however_encoded(
    served: tuple[str, Path],
) -> None:
    url, output = served
    queries = [
        f"{name}={value}"
        for token in (OPERATOR_TOKEN, VIEWER_TOKEN)
        for name in ("token", "%74oken", "TOKEN")
        for value in (token, percent_encoded(token))
    ]
    routes = route_table(docs=True)
    assert ("GET", "/docs", {}) in routes and ("WEBSOCKET", "/api/live", {}) in routes
    ws_url = url.replace("http://", "ws://")
    with httpx.Client(base_url=url, timeout=30.0) as client:
        for method, path, _ in routes:
            for query in queries:
                for headers in ({}, OPERATOR_HEADERS):
                    if method == "WEBSOCKET":
                        address = f"{ws_url}{path}?{query}"
                        with (
                            contextlib.suppress(InvalidStatus),
                            connect(address, additional_headers=headers) as websocket,
                        ):
                            websocket.recv(timeout=10)
                        continue
                    with client.stream(method, f"{path}?{query}", headers=headers) as answer:
                        assert answer.status_code < 500, f"{method} {path}: {answer.status_code}"
        client.get(f"/?{queries[0]}")  # how the UI is opened
    log = output.read_text()
    assert "WebSocket /api/live?token=…" in log and "/docs?%74oken=…" in log  # logged, scrubbed
    for token in (OPERATOR_TOKEN, VIEWER_TOKEN):
        for written in (token, percent_encoded(token)):
            assert written.lower() not in log.lower(), f"{written} is in the log"


@pytest.mark.timeout(400)
def test_forwarded_headers_are_not_believed_by_default(served: tuple[str, Path]) -> None:
    """Forged X-Forwarded-For addresses do not reset the sign-in limit, nor does a forged
    X-Forwarded-Proto make the cookie Secure on plain HTTP."""
    url, _ = served
    with httpx.Client(base_url=url, timeout=30.0) as client:
        signed_in = client.post(
            "/api/session", json={"token": VIEWER_TOKEN}, headers={"X-Forwarded-Proto": "https"}
        )
        assert signed_in.status_code == 200
        assert all("secure" not in c.lower() for c in signed_in.headers.get_list("set-cookie"))
        answers = [
            client.post(
                "/api/session",
                json={"token": "a guess"},
                headers={"X-Forwarded-For": f"10.0.0.{i}"},
            ).status_code
            for i in range(15)
        ]
        assert answers == [401] * 10 + [429] * 5
        right = client.post(
            "/api/session", json={"token": OPERATOR_TOKEN}, headers={"X-Forwarded-For": "10.9.9.9"}
        )
        assert right.status_code == 429


@pytest.mark.slow  # a server of its own
@pytest.mark.timeout(400)
def test_forwarded_headers_are_believed_from_the_proxy_named(tmp_path: Path) -> None:
    with (
        gyre_served(tmp_path, "--behind-proxy", "127.0.0.1") as url,
        httpx.Client(base_url=url, timeout=30.0) as client,
    ):
        for i in range(15):  # fifteen clients behind the proxy, one wrong token each
            forged = {"X-Forwarded-For": f"10.0.0.{i}"}
            guess = client.post("/api/session", json={"token": "a guess"}, headers=forged)
            assert guess.status_code == 401
        forwarded = {"X-Forwarded-For": "10.0.0.1", "X-Forwarded-Proto": "https"}
        signed_in = client.post("/api/session", json={"token": OPERATOR_TOKEN}, headers=forwarded)
        assert signed_in.status_code == 200
        cookies = signed_in.headers.get_list("set-cookie")
        assert len(cookies) == 2 and all("secure" in cookie.lower() for cookie in cookies)
        for _ in range(10):  # one client behind the proxy is limited as any client is
            client.post("/api/session", json={"token": "a guess"}, headers=forwarded)
        limited = client.post("/api/session", json={"token": OPERATOR_TOKEN}, headers=forwarded)
        assert limited.status_code == 429


@pytest.mark.timeout(400)
def test_a_websocket_message_over_the_body_limit_closes_the_socket(
    served: tuple[str, Path],
) -> None:
    url, _ = served
    ws_url = url.replace("http://", "ws://") + "/api/live"
    viewer = {"Authorization": f"Bearer {VIEWER_TOKEN}"}
    with (
        connect(ws_url, additional_headers=viewer, max_size=None) as websocket,
        pytest.raises(ConnectionClosed) as closed,
    ):
        # Sent uncompressed, the message may still be going out when the server closes.
        websocket.send("x" * (8 * 1024 * 1024))
        for _ in range(1000):  # a few seconds of frames: the server kept the socket
            websocket.recv(timeout=30)
    # The server closes with 1009 (message too big), then drops the connection: a client still
    # sending the rest of the message may see it reset before the close frame reaches it.
    assert closed.value.rcvd is None or closed.value.rcvd.code == 1009
