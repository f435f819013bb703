"""Browser-test fixtures: the built UI, a real uvicorn on the simulated rig, Debian's Chromium.

The server has the tests' operator and viewer tokens. `rest` calls it with the operator's token;
`page` is a browser page signed in as the operator the way the UI signs in (its context holds the
session cookie, and the UI sends the CSRF token), `signed_out_page` one that never signed in.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from playwright.sync_api import Browser, BrowserContext, Page, expect

from tests.api.utils import OPERATOR_HEADERS, OPERATOR_TOKEN, VIEWER_TOKEN
from tests.waiting import wait_until

REPO = Path(__file__).resolve().parents[2]
FRONTEND = REPO / "frontend"
DIST = FRONTEND / "dist"
SIM_SPEED = float(os.environ.get("GYRE_TEST_SIM_SPEED", "10"))
# A short paper schedule: 2 runs of a1^k a0^k a1^k a0^10, k = 1..4 = 140 revolutions (100 s sim).
EXPLORATION = {"schedule": "paper", "runs": 2, "k_min": 1, "k_max": 4}
EXPLORATION_REVOLUTIONS = 140
FIT_ALPHA = 1.0
FIT_STATES = 8
UVICORN = [sys.executable, "-m", "uvicorn", "app.main:create_app", "--factory"]

expect.set_options(timeout=30_000)


class Rest:
    """The server's REST API over the standard library, as the operator (token header)."""

    def __init__(self, base_url: str) -> None:
        self.base_url = base_url

    def request(self, method: str, path: str, body: Any = None) -> urllib.request.Request:
        data = None if body is None else json.dumps(body).encode()
        headers = {"Content-Type": "application/json", **OPERATOR_HEADERS}
        return urllib.request.Request(self.base_url + path, data, headers, method=method)

    def call(
        self, method: str, path: str, body: Any = None, timeout_s: float = 30
    ) -> tuple[int, Any]:
        try:
            request = self.request(method, path, body)
            with urllib.request.urlopen(request, timeout=timeout_s) as response:
                return response.status, json.loads(response.read() or b"null")
        except urllib.error.HTTPError as error:
            return error.code, json.loads(error.read() or b"null")

    def get(self, path: str) -> Any:
        status, payload = self.call("GET", path)
        assert status == 200, f"GET {path} → {status}: {payload}"
        return payload

    def post(self, path: str, body: Any = None, timeout_s: float = 30) -> Any:
        status, payload = self.call("POST", path, body, timeout_s)
        assert status in (200, 201), f"POST {path} → {status}: {payload}"
        return payload

    def wait_run(self, run_id: int) -> dict:
        return wait_until(
            lambda: self.get(f"/api/runs/{run_id}"),
            lambda run: run["status"] != "running",
            f"run {run_id} to end",
            interval_s=0.25,
        )


def _run(cmd: list[str], cwd: Path) -> None:
    result = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if result.returncode != 0:
        output = f"{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
        pytest.fail(f"{' '.join(cmd)} failed in {cwd}:\n{output}")


def _dist_is_stale() -> bool:
    index = DIST / "index.html"
    if not index.exists():
        return True
    built = index.stat().st_mtime
    sources = [FRONTEND / "index.html", FRONTEND / "package.json", *(FRONTEND / "src").rglob("*")]
    return any(path.stat().st_mtime > built for path in sources if path.is_file())


@pytest.fixture(scope="session")
def frontend_dist() -> Path:
    """frontend/dist, built (`npm ci && npm run build`) when missing or older than its sources."""
    if not _dist_is_stale():
        return DIST
    npm = shutil.which("npm")
    if npm is None:
        pytest.fail("npm is not installed: the browser tests need it to build frontend/dist")
    if not (FRONTEND / "node_modules").is_dir():
        _run([npm, "ci", "--no-audit", "--no-fund"], FRONTEND)
    _run([npm, "run", "build"], FRONTEND)
    return DIST


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture(scope="session")
def server_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The server's working directory: its database and its log."""
    return tmp_path_factory.mktemp("server")


@pytest.fixture(scope="session")
def database_url(server_dir: Path) -> str:
    """The server's SQLite database, for tests that record what the server cannot (an old run)."""
    return f"sqlite:///{server_dir / 'gyre.db'}"


@pytest.fixture(scope="session")
def base_url(frontend_dist: Path, server_dir: Path, database_url: str) -> Iterator[str]:
    """A real uvicorn serving the API and the built UI on the simulated rig, with a new database."""
    port = _free_port()
    env = os.environ | {
        "GYRE_DB_URL": database_url,
        "GYRE_SIM_SPEED": str(SIM_SPEED),
        "GYRE_FRONTEND_DIR": str(frontend_dist),
        "GYRE_RIG": "sim",
        "GYRE_TOKEN": OPERATOR_TOKEN,
        "GYRE_VIEWER_TOKEN": VIEWER_TOKEN,
        "GYRE_VIDEO": "on",  # as shipped, whatever the test that starts it: one server for all
        "GYRE_VIDEO_ENCODER": "nice",  # not idle: on cores kept busy it would get no time
        "GYRE_VIDEO_DIR": str(server_dir / "videos"),
        # A whole 530-revolution run may wait for the encoder on a loaded machine: none dropped.
        "GYRE_VIDEO_MAX_BACKLOG_MB": "512",
    }
    log_path = server_dir / "server.log"
    with log_path.open("w") as log:
        server = subprocess.Popen(
            [*UVICORN, "--host", "127.0.0.1", "--port", str(port)],
            cwd=REPO,
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    url = f"http://127.0.0.1:{port}"
    try:

        def answers() -> bool:
            if server.poll() is not None:
                log_tail = log_path.read_text()[-4000:]
                pytest.fail(f"the server exited ({server.returncode}):\n{log_tail}")
            try:
                with urllib.request.urlopen(Rest(url).request("GET", "/api/rig"), timeout=2):
                    return True
            except OSError:
                return False

        try:
            wait_until(answers, what="the server to answer", interval_s=0.25)
        except TimeoutError as error:
            pytest.fail(f"{error}:\n{log_path.read_text()[-4000:]}")
        yield url
    finally:
        server.terminate()
        try:
            server.wait(timeout=15)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()


@pytest.fixture(scope="session")
def rest(base_url: str) -> Rest:
    return Rest(base_url)


@pytest.fixture(autouse=True)
def idle_rig(rest: Rest) -> None:
    """Each test starts with the rig out of e-stop and no run on."""
    rig = rest.get("/api/rig")
    if rig["mode"] == "estop":
        rest.post("/api/rig/reset")
    if rig["run"] is not None and rig["run"]["status"] == "running":
        rest.post("/api/rig/stop")
        rest.wait_run(rig["run"]["id"])


def sign_in(context: BrowserContext, token: str) -> dict:
    """Exchanges the token for the session cookies of `context`, as the UI does; the session."""
    response = context.request.post("/api/session", data={"token": token})
    assert response.status == 200, f"POST /api/session → {response.status}: {response.text()}"
    return response.json()


@pytest.fixture
def signed_out_page(
    browser: Browser, base_url: str, tmp_path: Path, request: pytest.FixtureRequest
) -> Iterator[Page]:
    """A fresh page that never signed in; its final screenshot is saved in tmp_path."""
    context = browser.new_context(base_url=base_url, viewport={"width": 1400, "height": 900})
    page = context.new_page()
    page_errors: list[str] = []
    page.on("pageerror", lambda error: page_errors.append(str(error)))
    yield page
    screenshot = tmp_path / f"{request.node.name}.png"
    page.screenshot(path=screenshot, full_page=True)
    print(f"screenshot: {screenshot}")
    context.close()
    assert not page_errors, f"uncaught errors in the page: {page_errors}"


@pytest.fixture
def page(signed_out_page: Page) -> Page:
    """A fresh page whose context is signed in as the operator (the session cookie is set)."""
    sign_in(signed_out_page.context, OPERATOR_TOKEN)
    return signed_out_page


def screenshot(page: Page, tmp_path: Path, name: str) -> Path:
    """Saves an intermediate screenshot of the page under tmp_path."""
    path = tmp_path / f"{name}.png"
    page.screenshot(path=path, full_page=True)
    return path


@pytest.fixture(scope="session")
def explored_run(rest: Rest) -> int:
    """A completed exploration run of the short paper schedule (the Live test's, if it ran)."""
    for run in rest.get("/api/runs")["items"]:
        if run["kind"] == "exploration" and run["status"] == "completed":
            return run["id"]
    rig = rest.get("/api/rig")
    if rig["mode"] == "estop":
        rest.post("/api/rig/reset")
    run = rest.post("/api/runs/exploration", EXPLORATION)
    assert rest.wait_run(run["id"])["status"] == "completed"
    return run["id"]


@pytest.fixture(scope="session")
def fitted_model(rest: Rest, explored_run: int) -> dict:
    """A model fitted with α = 1 to the exploration run (the Models test's, if it ran first)."""
    for model in rest.get("/api/models")["items"]:
        if model["alpha"] == FIT_ALPHA and explored_run in model["run_ids"]:
            return model
    return rest.post(
        "/api/models", {"run_ids": [explored_run], "alpha": FIT_ALPHA, "n_states": FIT_STATES}
    )
