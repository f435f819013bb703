"""Tick timing of the served rig at real time under load: WebSocket clients and a status poller.

    .venv/bin/python benchmarks/service_timing.py [--duration 60] [--clients 20] [--poll-hz 20]

The server runs in this process (the sim rig at speed 1, recording a random exploration); the
clients run in another process. Prints the tick period error p99 and the clock's overruns.
"""

from __future__ import annotations

import argparse
import asyncio
import multiprocessing
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np
import uvicorn
from websockets.asyncio.client import connect

from app.config import Settings
from app.main import create_app
from app.service.rig_service import RigService

TARGET_P99_MS = 2.0
# The server listens on 127.0.0.1 only, for the length of the run; the clients send this token.
TOKEN = "service-timing-benchmark"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


async def _client(websocket, duration_s: float) -> int:
    received = 0
    end = time.monotonic() + duration_s
    while (left := end - time.monotonic()) > 0:
        try:
            await asyncio.wait_for(websocket.recv(), timeout=left)
        except TimeoutError:
            break
        received += 1
    await websocket.close()
    return received


async def _poller(url: str, hz: float, duration_s: float) -> list[float]:
    latencies = []
    async with httpx.AsyncClient(base_url=url, headers=AUTH) as http:
        end = time.monotonic() + duration_s
        next_poll = time.monotonic()
        while next_poll < end:
            started = time.perf_counter()
            (await http.get("/api/rig")).raise_for_status()
            latencies.append(1000.0 * (time.perf_counter() - started))
            next_poll += 1.0 / hz
            await asyncio.sleep(max(0.0, next_poll - time.monotonic()))
    return latencies


async def _load(url: str, clients: int, hz: float, duration_s: float, results) -> None:
    """Connect every client, say "ready", then load the server for the duration."""
    ws_url = url.replace("http://", "ws://") + "/api/live"
    websockets = [await connect(ws_url, additional_headers=AUTH) for _ in range(clients)]
    results.put("ready")
    outcome = await asyncio.gather(
        _poller(url, hz, duration_s), *(_client(ws, duration_s) for ws in websockets)
    )
    results.put((outcome[1:], outcome[0]))


def load_process(url: str, clients: int, hz: float, duration_s: float, results) -> None:
    asyncio.run(_load(url, clients, hz, duration_s, results))


def record_tick_starts(rig: RigService) -> list[float]:
    """Wrap the loop clock's wait so that every tick's wake-up time is recorded."""
    starts: list[float] = []
    wait_next = rig.loop.clock.wait_next

    def timed_wait() -> None:
        wait_next()
        starts.append(time.perf_counter())

    rig.loop.clock.wait_next = timed_wait
    return starts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="seconds of load")
    parser.add_argument("--clients", type=int, default=20, help="WebSocket clients")
    parser.add_argument("--poll-hz", type=float, default=20.0, help="GET /api/rig per second")
    parser.add_argument("--port", type=int, default=8765)
    args = parser.parse_args()

    directory = Path(tempfile.mkdtemp(prefix="gyre-bench-"))
    settings = Settings(
        db_url=f"sqlite:///{directory / 'gyre.db'}",
        sim_speed=1.0,
        port=args.port,
        frontend_dir=directory / "none",
        token=TOKEN,
    )
    app = create_app(settings)
    server = uvicorn.Server(uvicorn.Config(app, port=args.port, log_level="warning"))
    threading.Thread(target=server.run, daemon=True).start()
    while not server.started:
        time.sleep(0.05)
    url = f"http://127.0.0.1:{args.port}"
    rig: RigService = app.state.rig
    period_s = rig.loop.clock.period_s
    revolutions = int(args.duration / (8 * period_s)) + 10
    body = {"schedule": "random", "revolutions": revolutions, "p_a1": 0.5}
    httpx.post(f"{url}/api/runs/exploration", json=body, headers=AUTH).raise_for_status()

    spawn = multiprocessing.get_context("spawn")
    results = spawn.Queue()
    load = spawn.Process(
        target=load_process, args=(url, args.clients, args.poll_hz, args.duration, results)
    )
    load.start()
    assert results.get() == "ready"
    starts = record_tick_starts(rig)
    overruns_before = rig.loop.clock.overruns
    received, latencies = results.get()
    load.join()
    overruns = rig.loop.clock.overruns - overruns_before
    ticks = np.array(starts)
    server.should_exit = True

    error_ms = 1000.0 * np.abs(np.diff(ticks) - period_s)
    stats = rig.loop.stats()
    period_ms = 1000 * period_s
    print(f"{len(ticks)} ticks over {args.duration:.0f} s at real time, period {period_ms:.0f} ms")
    print(
        f"tick period error: p50 {np.percentile(error_ms, 50):.3f} ms, "
        f"p99 {np.percentile(error_ms, 99):.3f} ms, max {error_ms.max():.3f} ms"
    )
    print(f"overruns: {overruns}")
    met = np.percentile(error_ms, 99) <= TARGET_P99_MS and overruns == 0
    print(f"target (p99 <= {TARGET_P99_MS} ms, no overruns): {'met' if met else 'NOT met'}")
    print(f"tick duration: p50 {stats.tick_p50_ms:.2f} ms, p99 {stats.tick_p99_ms:.2f} ms")
    print(
        f"{args.clients} WebSocket clients: "
        f"{min(received, default=0)}–{max(received, default=0)} messages each; "
        f"dropped by the server: {app.state.broadcaster.dropped}"
    )
    print(
        f"GET /api/rig: {len(latencies)} polls, latency p50 {np.percentile(latencies, 50):.2f} ms, "
        f"p99 {np.percentile(latencies, 99):.2f} ms"
    )


if __name__ == "__main__":
    main()
