"""Run the server as a real uvicorn process on a free port, as a deployment would."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx

from tests.api.utils import OPERATOR_HEADERS, OPERATOR_TOKEN, VIEWER_TOKEN
from tests.waiting import wait_until


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@dataclass
class Server:
    process: subprocess.Popen
    url: str
    http: httpx.Client

    @property
    def ws_url(self) -> str:
        return self.url.replace("http://", "ws://") + "/api/live"

    @property
    def ws_headers(self) -> dict[str, str]:
        """The operator's credentials, for `websockets` clients (`additional_headers=`)."""
        return dict(OPERATOR_HEADERS)

    def kill(self) -> None:
        """SIGKILL: no lifespan shutdown, no flush; what a power cut of the process looks like."""
        self.process.send_signal(signal.SIGKILL)
        self.process.wait(timeout=10)


def start_server(
    db_url: str, sim_speed: float, log: Path, env: dict[str, str | None] | None = None
) -> Server:
    """A server with the tests' operator and viewer tokens, no UI and no fit warm-up (`env` may
    override any of these settings, None unsets one); `http` sends the operator's token."""
    port = free_port()
    environment = (
        os.environ
        | {
            "GYRE_DB_URL": db_url,
            "GYRE_SIM_SPEED": str(sim_speed),
            "GYRE_FRONTEND_DIR": str(log.parent / "no-frontend"),
            "GYRE_TOKEN": OPERATOR_TOKEN,
            "GYRE_VIEWER_TOKEN": VIEWER_TOKEN,
            # The server answers once its fit worker is warm; these tests need no fast first fit.
            "GYRE_FIT_WARM_UP": "false",
        }
        | (env or {})
    )
    command = [sys.executable, "-m", "uvicorn", "--factory", "app.main:create_app"]
    command += ["--host", "127.0.0.1", "--port", str(port), "--log-level", "warning"]
    with log.open("ab") as output:
        process = subprocess.Popen(
            command,
            env={name: value for name, value in environment.items() if value is not None},
            stdout=output,
            stderr=subprocess.STDOUT,
        )
    url = f"http://127.0.0.1:{port}"
    http = httpx.Client(base_url=url, timeout=120.0, headers=OPERATOR_HEADERS)

    def answers() -> bool:
        if process.poll() is not None:
            raise RuntimeError(f"server exited with {process.returncode}: {log.read_text()}")
        with contextlib.suppress(httpx.TransportError):
            return http.get("/api/rig").status_code == 200
        return False

    try:
        wait_until(answers, what="the server to answer", interval_s=0.1)
    except TimeoutError as error:
        process.kill()
        raise TimeoutError(f"{error}: {log.read_text()}") from None
    return Server(process, url, http)


@contextlib.contextmanager
def running_server(
    db_url: str, sim_speed: float, log: Path, env: dict[str, str | None] | None = None
) -> Iterator[Server]:
    """A server for the duration of the block, stopped gracefully (SIGTERM) afterwards."""
    server = start_server(db_url, sim_speed, log, env)
    try:
        yield server
    finally:
        server.http.close()
        if server.process.poll() is None:
            server.process.terminate()
            server.process.wait(timeout=30)


def wait_for_run(server: Server, run_id: int, timeout_s: float = 120.0) -> dict:
    return wait_until(
        lambda: server.http.get(f"/api/runs/{run_id}").json(),
        lambda run: run["status"] != "running",
        f"run {run_id} to end",
        timeout_s,
        interval_s=0.1,
    )
