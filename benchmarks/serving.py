"""`gyre serve` in a process of its own, as a user starts it: for the benchmarks that time it."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass

import httpx
import psutil


@dataclass(frozen=True)
class Served:
    """A client of the server, its process, and the seconds from launch until it answered."""

    http: httpx.Client
    process: psutil.Process
    start_s: float


@contextlib.contextmanager
def gyre_serve(
    port: int,
    token: str,
    environment: dict[str, str],
    timeout_s: float = 60.0,
    startup_timeout_s: float = 120.0,
) -> Iterator[Served]:
    """The server with these GYRE_ variables (no UI), once GET /api/rig answers; stopped after."""
    env = os.environ | {"GYRE_TOKEN": token, "GYRE_FRONTEND_DIR": "/nonexistent"} | environment
    command = [sys.executable, "-m", "app.cli", "serve", "--port", str(port)]
    started = time.perf_counter()
    process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    headers = {"Authorization": f"Bearer {token}"}
    http = httpx.Client(base_url=f"http://127.0.0.1:{port}", headers=headers, timeout=timeout_s)
    try:
        deadline = time.monotonic() + startup_timeout_s
        while True:
            with contextlib.suppress(httpx.TransportError):
                if http.get("/api/rig").status_code == 200:
                    break
            if process.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"gyre serve did not start: {process.stderr.read().decode()}")
            time.sleep(0.02)
        yield Served(http, psutil.Process(process.pid), time.perf_counter() - started)
    finally:
        http.close()
        process.terminate()
        process.wait(timeout=60)
