"""A lab's load: 25 concurrent fits on 200 000 stored transitions while the rig explores at real
time under 50 WebSocket viewers. Every fit answers 201, 202 or 429, no revolution is lost, the
rig never e-stops, and the loop keeps its ticks.

    .venv/bin/python benchmarks/fit_load.py [--transitions 200000] [--fits 25] [--viewers 50]
        [--revolutions 250] [--json] [--no-record]

Seeds a fresh SQLite database as benchmarks/fit_scale.py does, serves it in this process (the
simulated rig at speed 1; each tick's wake-up is recorded here, as benchmarks/service_timing.py
does, which no client of `gyre serve` could see), starts a random exploration, and from another
process connects the viewers and sends the fits at once (N_s = 10, 5 seeds, a different α
each, as the UI sends them; every fifth by POST /api/models/jobs). Once the exploration ends:
the fits' statuses, the run's revolutions done against its stored transitions and the
revolution messages each viewer received, the rig's e-stop, and the tick error.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing
import tempfile
import time
from collections import Counter
from pathlib import Path

import httpx
import numpy as np
from fit_scale import seed_database  # sibling scripts: run as python benchmarks/fit_load.py
from results import record
from service_timing import AUTH, TOKEN, record_tick_starts, serve_in_thread
from sqlalchemy import func, select
from websockets.asyncio.client import connect

from app.config import Settings
from app.service.rig_service import RigService
from app.storage.models import TransitionRow

TARGET_P99_MS = 1.0
FIT = {"n_states": 10, "seeds": [0, 1, 2, 3, 4]}
FIT_TIMEOUT_S = 1800.0
# Every JOBS_EVERY-th fit goes to POST /api/models/jobs (202), the others wait for their model.
JOBS_EVERY = 5


async def _viewer(websocket, run_id: int) -> int:
    """The revolution messages of the run (its settling holds left out) this viewer received
    until the run ended."""
    revolutions = 0
    while True:
        message = json.loads(await websocket.recv())
        if message["type"] == "revolution" and message["run_id"] == run_id:
            revolutions += not message["settling"]
        elif (
            message["type"] == "run"
            and message["run"]["id"] == run_id
            and message["run"]["status"] != "running"
        ):
            return revolutions


async def _fit(http: httpx.AsyncClient, number: int, run_ids: list[int]) -> tuple[int, float]:
    body = {"run_ids": run_ids, "alpha": number / 10, **FIT}
    path = "/api/models/jobs" if number % JOBS_EVERY == JOBS_EVERY - 1 else "/api/models"
    started = time.perf_counter()
    response = await http.post(path, json=body)
    return response.status_code, time.perf_counter() - started


async def _load(url: str, args: argparse.Namespace, run_ids: list[int], out) -> None:
    """Connect the viewers, start the exploration, send every fit at once, and wait for the
    fits' answers and the exploration's end."""
    ws_url = url.replace("http://", "ws://") + "/api/live"
    viewers = [await connect(ws_url, additional_headers=AUTH) for _ in range(args.viewers)]
    limits = httpx.Limits(max_connections=None, max_keepalive_connections=None)
    async with httpx.AsyncClient(
        base_url=url, headers=AUTH, limits=limits, timeout=FIT_TIMEOUT_S
    ) as http:
        body = {"schedule": "random", "revolutions": args.revolutions, "p_a1": 0.5}
        run = await http.post("/api/runs/exploration", json=body)
        run.raise_for_status()
        run_id = run.json()["id"]
        watching = [asyncio.create_task(_viewer(websocket, run_id)) for websocket in viewers]
        fits = await asyncio.gather(*(_fit(http, n, run_ids) for n in range(args.fits)))
    revolutions = await asyncio.gather(*watching)
    for websocket in viewers:
        await websocket.close()
    out.put((run_id, fits, revolutions))


def load_process(url: str, args: argparse.Namespace, run_ids: list[int], out) -> None:
    asyncio.run(_load(url, args, run_ids, out))


def main() -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--transitions", type=int, default=200_000)
    parser.add_argument("--fits", type=int, default=25)
    parser.add_argument("--viewers", type=int, default=50)
    parser.add_argument("--revolutions", type=int, default=250, help="of the exploration")
    parser.add_argument("--port", type=int, default=8768)
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    parser.add_argument("--no-record", action="store_true", help="keep out of results.json")
    args = parser.parse_args()

    directory = Path(tempfile.mkdtemp(prefix="gyre-fit-load-"))
    db_url = f"sqlite:///{directory / 'gyre.db'}"
    run_ids = seed_database(db_url, args.transitions)
    settings = Settings(
        db_url=db_url, sim_speed=1.0, port=args.port, frontend_dir=directory / "none", token=TOKEN
    )
    app, server, url = serve_in_thread(settings)
    rig: RigService = app.state.rig
    starts = record_tick_starts(rig)
    overruns_before = rig.loop.clock.overruns
    spawn = multiprocessing.get_context("spawn")
    out = spawn.Queue()
    load = spawn.Process(target=load_process, args=(url, args, run_ids, out))
    load.start()
    run_id, fits, revolutions_received = out.get()
    load.join()
    overruns = rig.loop.clock.overruns - overruns_before
    ticks = np.array(starts)
    status = httpx.get(f"{url}/api/rig", headers=AUTH).json()
    explored = httpx.get(f"{url}/api/runs/{run_id}", headers=AUTH).json()
    with app.state.session_factory() as session:
        stored = session.scalar(select(func.count()).where(TransitionRow.run_id == run_id))
    server.should_exit = True

    period_s = rig.loop.clock.period_s
    error_ms = 1000.0 * np.abs(np.diff(ticks) - period_s)
    answers = Counter(code for code, _ in fits)
    figures = {
        "stored_transitions": args.transitions,
        "fits": args.fits,
        "viewers": args.viewers,
        "answers": {str(code): n for code, n in sorted(answers.items())},
        "server_errors": sum(n for code, n in answers.items() if code >= 500),
        "fit_answer_max_s": max(seconds for _, seconds in fits),
        "exploration_status": explored["status"],
        "revolutions_done": explored["revolutions_done"],
        "transitions_recorded": stored,
        "revolutions_broadcast_min": min(revolutions_received),
        "estop_reason": status["estop_reason"],
        "ticks": len(ticks),
        "tick_error_p99_ms": float(np.percentile(error_ms, 99)),
        "tick_error_max_ms": float(error_ms.max()),
        "overruns": overruns,
        "scheduling": status["stats"]["scheduling"],
    }
    f = figures
    f["revolutions_lost"] = max(
        f["revolutions_done"] - f["transitions_recorded"],
        f["revolutions_done"] - f["revolutions_broadcast_min"],
    )
    f["met"] = (
        set(answers) <= {201, 202, 429}
        and f["exploration_status"] == "completed"
        and f["revolutions_done"] == f["transitions_recorded"] == f["revolutions_broadcast_min"]
        and f["estop_reason"] is None
        and f["tick_error_p99_ms"] <= TARGET_P99_MS
    )
    print(
        f"{args.fits} fits on {args.transitions:,} transitions under {args.viewers} viewers: "
        f"answers {f['answers']} (the last after {f['fit_answer_max_s']:.0f} s)"
    )
    print(
        f"exploration {f['exploration_status']}: {f['revolutions_done']} revolutions, "
        f"{f['transitions_recorded']} stored, ≥ {f['revolutions_broadcast_min']} broadcast to "
        f"each viewer; e-stop: {f['estop_reason']}"
    )
    print(
        f"tick error p99 {f['tick_error_p99_ms']:.3f} ms (≤ {TARGET_P99_MS}), max "
        f"{f['tick_error_max_ms']:.1f} ms, {overruns} overruns; loop thread {f['scheduling']}"
    )
    print(f"targets: {'met' if f['met'] else 'NOT met'}")
    if args.json:
        print(json.dumps(figures))
    if not args.no_record:
        record("fit_load", figures)
    return figures


if __name__ == "__main__":
    main()
