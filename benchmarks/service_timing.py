"""Viewers and the video cost the loop nothing: tick timing of the served rig under viewers,
with each run's video recorded and without.

    .venv/bin/python benchmarks/service_timing.py [--duration 60] [--clients 50] [--mjpeg 10]
        [--pollers 5] [--poll-hz 20] [--video on|off|both] [--rounds 12] [--repeat 1]
        [--warm-up 20] [--sim-speed 1] [--video-preset veryfast]

The server runs in this process (the sim rig at `--sim-speed`, 1: real time, recording a random
exploration); the clients run in another: WebSocket clients of /api/live, MJPEG clients of
/api/camera.mjpg and one of GET /api/camera.jpg; each poller of GET /api/rig in one of its own.
Prints (and records in benchmarks/results.json) the tick period error (against the wall-clock
period: the loop's divided by the sim speed), overruns, JPEG encodings per frame, the server's
RSS growth and the latency of GET /api/rig, against the targets of issue 12. `--video both` (the
default) measures a fresh server with video (GYRE_VIDEO on, as shipped) and one without, one
after the other, and records the two tick errors side by side (`service_timing_video`, or
`service_timing_video_xSPEED` at another sim speed, `…_PRESET` with another `--video-preset`):
issue 24's "tick error unchanged with video on". It runs `--rounds` (12) pairs in the order
on, off, off, on, on, off, and records each side's runs in that order: a round's rise is its
on − off, and the README judges the median round's rise by its distribution-free interval
(`doc_numbers/benchmarks.py`), which the host's spells of noise in a few rounds do not move.
Run it on a quiet machine all the same.
"""

from __future__ import annotations

import argparse
import asyncio
import http.client
import multiprocessing
import statistics
import tempfile
import threading
import time
import urllib.parse
from pathlib import Path
from typing import get_args

import httpx
import numpy as np
import psutil
import uvicorn
from fastapi import FastAPI
from results import record  # a sibling script: run as python benchmarks/service_timing.py
from websockets.asyncio.client import connect

from app.commands.serve import uvicorn_options
from app.config import Settings
from app.main import create_app
from app.service.rig_service import RigService
from app.storage.video_encoder import DEFAULT_PRESET, Preset

TARGET_P99_MS = 1.0
TARGET_RSS_GROWTH_MB = 20.0
TARGET_RIG_P99_MS = 10.0
CAMERA_JPEG_HZ = 5.0
# The server listens on 127.0.0.1 only, for the length of the run; the clients send this token.
TOKEN = "service-timing-benchmark"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


async def _websocket_client(websocket, duration_s: float) -> int:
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


async def _mjpeg_client(http: httpx.AsyncClient, duration_s: float) -> int:
    """JPEG parts received from one MJPEG stream over the duration."""
    parts = 0
    end = time.monotonic() + duration_s
    async with http.stream("GET", "/api/camera.mjpg") as stream:
        async for chunk in stream.aiter_raw():
            parts += chunk.count(b"--frame\r\n")
            if time.monotonic() >= end:
                break
    return parts


async def _poller(http: httpx.AsyncClient, path: str, hz: float, duration_s: float) -> list[float]:
    latencies = []
    end = time.monotonic() + duration_s
    next_poll = time.monotonic()
    while next_poll < end:
        started = time.perf_counter()
        (await http.get(path)).raise_for_status()
        latencies.append(1000.0 * (time.perf_counter() - started))
        next_poll += 1.0 / hz
        await asyncio.sleep(max(0.0, next_poll - time.monotonic()))
    return latencies


async def _load(url: str, args: argparse.Namespace, results) -> None:
    """Connect every client, say "ready", then load the server for the duration."""
    ws_url = url.replace("http://", "ws://") + "/api/live"
    websockets = [await connect(ws_url, additional_headers=AUTH) for _ in range(args.clients)]
    limits = httpx.Limits(max_connections=None, max_keepalive_connections=None)
    async with httpx.AsyncClient(base_url=url, headers=AUTH, limits=limits, timeout=30) as http:
        results.put("ready")
        d = args.duration
        outcome = await asyncio.gather(
            _poller(http, "/api/camera.jpg", CAMERA_JPEG_HZ, d),
            asyncio.gather(*(_mjpeg_client(http, d) for _ in range(args.mjpeg))),
            asyncio.gather(*(_websocket_client(ws, d) for ws in websockets)),
        )
    jpeg_latencies, mjpeg_parts, ws_messages = outcome
    results.put((len(jpeg_latencies), mjpeg_parts, ws_messages))


def poll_rig_process(url: str, args: argparse.Namespace, phase: float, results) -> None:
    """One viewer polling GET /api/rig, in a process of its own with the standard library's
    client: the latency it measures is the server's, not the queueing of a client process busy
    with other streams on the same two cores. Its phase in the period is its own, as independent
    viewers' are: in step, every poll would queue behind the others."""
    parts = urllib.parse.urlsplit(url)
    connection = http.client.HTTPConnection(parts.hostname, parts.port, timeout=30)
    results.put("ready")
    latencies = []
    period_s = 1.0 / args.poll_hz
    next_poll = time.monotonic() + phase * period_s
    end = time.monotonic() + args.duration
    while next_poll < end:
        time.sleep(max(0.0, next_poll - time.monotonic()))
        started = time.perf_counter()
        connection.request("GET", "/api/rig", headers=AUTH)
        response = connection.getresponse()
        response.read()
        if response.status != 200:
            raise RuntimeError(f"GET /api/rig answered {response.status}")
        latencies.append(1000.0 * (time.perf_counter() - started))
        next_poll += period_s
    connection.close()
    results.put(latencies)


def load_process(url: str, args: argparse.Namespace, results) -> None:
    asyncio.run(_load(url, args, results))


def record_tick_starts(rig: RigService) -> list[float]:
    """Wrap the loop clock's wait so that every tick's wake-up time is recorded."""
    starts: list[float] = []
    wait_next = rig.loop.clock.wait_next

    def timed_wait() -> None:
        wait_next()
        starts.append(time.perf_counter())

    rig.loop.clock.wait_next = timed_wait
    return starts


def serve_in_thread(settings: Settings) -> tuple[FastAPI, uvicorn.Server, str]:
    """The app served by uvicorn on a thread of this process (only the server's own process sees
    each tick's wake-up), once it answers: the app, its server (`should_exit` stops it), its
    address."""
    app = create_app(settings)
    config = uvicorn.Config(app, **uvicorn_options(settings), log_level="warning")  # as served
    server = uvicorn.Server(config)
    name = f"uvicorn-{settings.port}"  # stop_serving joins it
    threading.Thread(target=server.run, name=name, daemon=True).start()
    while not server.started:
        time.sleep(0.05)
    return app, server, f"http://127.0.0.1:{settings.port}"


def stop_serving(server: uvicorn.Server, port: int) -> None:
    """Stop the server of `serve_in_thread` and wait for its shutdown (the rig, the recorder,
    the video encoder): the next measurement has the machine to itself."""
    server.should_exit = True
    for thread in threading.enumerate():
        if thread.name == f"uvicorn-{port}":
            thread.join()


def measure(args: argparse.Namespace, video: bool, port: int) -> dict:
    """One server (video on or off) under the clients for the duration: its figures."""
    directory = Path(tempfile.mkdtemp(prefix="gyre-bench-"))
    settings = Settings(
        db_url=f"sqlite:///{directory / 'gyre.db'}",
        sim_speed=args.sim_speed,
        port=port,
        frontend_dir=directory / "none",
        token=TOKEN,
        video=video,
        video_preset=args.video_preset,
    )
    app, server, url = serve_in_thread(settings)
    rig: RigService = app.state.rig
    period_s = rig.frame_interval_s  # on the wall clock
    revolutions = int(args.duration / (8 * period_s)) + 10
    body = {"schedule": "random", "revolutions": revolutions, "p_a1": 0.5}
    httpx.post(f"{url}/api/runs/exploration", json=body, headers=AUTH).raise_for_status()

    spawn = multiprocessing.get_context("spawn")
    results, polls = spawn.Queue(), spawn.Queue()
    load = spawn.Process(target=load_process, args=(url, args, results))
    pollers = [
        spawn.Process(target=poll_rig_process, args=(url, args, i / args.pollers, polls))
        for i in range(args.pollers)
    ]
    for process in (load, *pollers):
        process.start()
    # A client process that dies (refused past a cap, say) says nothing: wait no longer than this.
    patience_s = args.duration + 120.0
    ready = results.get(timeout=patience_s) == "ready"
    assert ready and all(polls.get(timeout=patience_s) == "ready" for _ in pollers)
    server_process = psutil.Process()
    rss_before = server_process.memory_info().rss
    starts = record_tick_starts(rig)
    overruns_before = rig.loop.clock.overruns
    frames_before, encoded_before = rig.loop.last_frame.index, app.state.camera_feed.encoded
    jpeg_polls, mjpeg_parts, ws_messages = results.get(timeout=patience_s)
    rig_latencies = [x for _ in pollers for x in polls.get(timeout=patience_s)]
    frames = rig.loop.last_frame.index - frames_before
    encoded = app.state.camera_feed.encoded - encoded_before
    rss_growth_mb = (server_process.memory_info().rss - rss_before) / 2**20
    for process in (load, *pollers):
        process.join()
    overruns = rig.loop.clock.overruns - overruns_before
    ticks = np.array(starts)
    stop_serving(server, settings.port)

    error_ms = 1000.0 * np.abs(np.diff(ticks) - period_s)
    stats = rig.loop.stats()
    status = rig.status()
    figures = {
        "video": video,
        "video_dropped_frames": status.video_dropped_frames,
        "sim_speed": args.sim_speed,
        "duration_s": args.duration,
        "websocket_clients": args.clients,
        "mjpeg_clients": args.mjpeg,
        "rig_pollers": args.pollers,
        "poll_hz": args.poll_hz,
        "ticks": len(ticks),
        "tick_error_p50_ms": float(np.percentile(error_ms, 50)),
        "tick_error_p99_ms": float(np.percentile(error_ms, 99)),
        "tick_error_max_ms": float(error_ms.max()),
        "overruns": overruns,
        "tick_p99_ms": stats.tick_p99_ms,
        "scheduling": stats.scheduling,
        "frames": frames,
        "jpeg_encodings": encoded,
        "mjpeg_parts_received": sum(mjpeg_parts),
        "camera_jpeg_polls": jpeg_polls,
        "websocket_messages_min": min(ws_messages, default=0),
        "websocket_messages_dropped": app.state.broadcaster.dropped,
        "rss_growth_mb": rss_growth_mb,
        "rig_polls": len(rig_latencies),
        "rig_p50_ms": float(np.percentile(rig_latencies, 50)),
        "rig_p99_ms": float(np.percentile(rig_latencies, 99)),
    }
    figures["met"] = (
        overruns == 0
        and figures["tick_error_p99_ms"] <= TARGET_P99_MS
        and encoded <= frames + 1  # the frame current as the minute starts may be encoded in it
        and rss_growth_mb <= TARGET_RSS_GROWTH_MB
        and figures["rig_p99_ms"] <= TARGET_RIG_P99_MS
    )
    f = figures
    print(
        f"video {'on' if video else 'off'}: {f['ticks']} ticks over {args.duration:.0f} s at "
        f"sim speed {args.sim_speed:g}, {1000 * period_s:.1f} ms"
    )
    print(
        f"tick period error: p50 {f['tick_error_p50_ms']:.3f} ms, p99 {f['tick_error_p99_ms']:.3f}"
        f" ms (≤ {TARGET_P99_MS}), max {f['tick_error_max_ms']:.3f} ms; overruns {overruns} (0)"
    )
    print(
        f"JPEG: {encoded} encodings for {frames} frames (≤ one each, + 1), shared by "
        f"{f['mjpeg_parts_received']} MJPEG parts to {args.mjpeg} clients and {jpeg_polls} "
        f"camera.jpg"
    )
    print(
        f"{args.clients} WebSocket clients: ≥ {f['websocket_messages_min']} messages each, "
        f"{f['websocket_messages_dropped']} dropped; server RSS growth {rss_growth_mb:.1f} MB "
        f"(≤ {TARGET_RSS_GROWTH_MB:.0f})"
    )
    print(
        f"GET /api/rig ({args.pollers} × {args.poll_hz:g} Hz): {f['rig_polls']} polls, p50 "
        f"{f['rig_p50_ms']:.2f} ms, p99 {f['rig_p99_ms']:.2f} ms (≤ {TARGET_RIG_P99_MS:.0f})"
    )
    print(f"loop thread: {stats.scheduling}")
    if video:
        print(f"video: {f['video_dropped_frames']} frames dropped by the encoder")
    print(f"targets: {'met' if figures['met'] else 'NOT met'}")
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="seconds of load")
    parser.add_argument("--clients", type=int, default=50, help="WebSocket clients")
    parser.add_argument("--mjpeg", type=int, default=10, help="MJPEG clients")
    parser.add_argument("--pollers", type=int, default=5, help="clients polling GET /api/rig")
    parser.add_argument("--poll-hz", type=float, default=20.0, help="polls per second each")
    parser.add_argument("--port", type=int, default=8765)
    parser.add_argument(
        "--video", choices=["on", "off", "both"], default="both", help="record runs' video"
    )
    parser.add_argument(
        "--video-preset",
        choices=get_args(Preset),
        default=DEFAULT_PRESET,
        help="x264's preset for the runs' video (GYRE_VIDEO_PRESET; default: the setting's)",
    )
    parser.add_argument("--sim-speed", type=float, default=1.0, help="1: real time")
    parser.add_argument(
        "--rounds",
        type=int,
        default=12,
        help="with --video both: pairs of servers, on then off, then off then on (ABBA: a drift "
        "of the machine's state falls on both alike); six are the fewest the README can judge",
    )
    parser.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="with --video on or off: servers one after another, each measured alone; the "
        "targets are met only if every run meets them",
    )
    parser.add_argument(
        "--warm-up",
        type=float,
        default=20.0,
        help="seconds of a first server, not counted: the first server of a process measured "
        "worse than those after it, whichever its video (p99 1.67 against 0.24 ms, on both)",
    )
    args = parser.parse_args()
    if args.warm_up > 0:
        print(f"warm-up, {args.warm_up:g} s, not counted:")
        measure(argparse.Namespace(**vars(args) | {"duration": args.warm_up}), True, args.port - 1)
    if args.video == "both":
        videos = [video for r in range(args.rounds) for video in (r % 2 == 0, r % 2 == 1)]
    else:
        videos = [args.video == "on"] * args.repeat
    measured: dict[bool, list[dict]] = {True: [], False: []}
    for i, video in enumerate(videos):
        measured[video].append(measure(args, video, args.port + i))
    if args.video == "both":
        record_comparison(args, measured[True], measured[False])
    elif args.sim_speed == 1.0:  # the speed table's row
        record_in_a_row(measured[args.video == "on"])


def record_in_a_row(runs: list[dict]) -> None:
    """Runs one after another: the worst run's figures (by tick error p99), every run's, and
    whether all met the targets."""
    worst = max(runs, key=lambda run: run["tick_error_p99_ms"])
    met = all(run["met"] for run in runs)
    print(f"{len(runs)} runs in a row: targets {'met' if met else 'NOT met'} in every run")
    record("service_timing", worst | {"runs": runs, "met": met})


def record_comparison(args: argparse.Namespace, on: list[dict], off: list[dict]) -> None:
    """The tick error with video on and off: each side's mean p99 and largest max, and each run's
    p99 and overruns, in round order (round i: on_runs[i] against off_runs[i])."""
    comparison: dict = {
        "sim_speed": args.sim_speed,
        "duration_s": args.duration,
        "video_preset": args.video_preset,
    }
    for side, runs in (("on", on), ("off", off)):
        comparison |= {
            f"tick_error_p99_ms_video_{side}": statistics.fmean(
                run["tick_error_p99_ms"] for run in runs
            ),
            f"tick_error_p99_ms_video_{side}_runs": [run["tick_error_p99_ms"] for run in runs],
            f"tick_error_max_ms_video_{side}": max(run["tick_error_max_ms"] for run in runs),
            f"overruns_video_{side}": statistics.fmean(run["overruns"] for run in runs),
            f"overruns_video_{side}_runs": [run["overruns"] for run in runs],
        }
    comparison["video_dropped_frames"] = sum(run["video_dropped_frames"] for run in on)
    print(
        "tick error p99 with video on "
        + ", ".join(f"{p:.3f}" for p in comparison["tick_error_p99_ms_video_on_runs"])
        + " ms, off "
        + ", ".join(f"{p:.3f}" for p in comparison["tick_error_p99_ms_video_off_runs"])
        + " ms"
    )
    suffix = "" if args.sim_speed == 1.0 else f"_x{args.sim_speed:g}"
    if args.video_preset != DEFAULT_PRESET:
        suffix += f"_{args.video_preset}"
    record(f"service_timing_video{suffix}", comparison)


if __name__ == "__main__":
    main()
