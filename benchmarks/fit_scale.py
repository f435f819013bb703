"""A fit of 10⁶ stored transitions through the API: wall time and peak memory of POST /api/models.

    .venv/bin/python benchmarks/fit_scale.py [--transitions 1000000] [--db-url URL]

Seeds a fresh database (SQLite by default; `--db-url` an empty one, e.g. PostgreSQL, recorded
as fit_scale_postgresql) with 10 exploration runs of paper-like transitions by bulk insert, their
blocks sealed as the recorder seals them, starts `gyre serve` on it (with
GYRE_MAX_FIT_TRANSITIONS at least the total), and times POST /api/models with the settings the
UI's fit form sends (frontend/src/views/models.ts: k-means on H̄, N_s = 10, seeds 0–4, α = 1)
on a fifth of the runs (200 000 transitions) and then on all of them: wall time, and the CPU
seconds of the server and its fit worker (the cost of the work itself when other programs load
the machine). Peak memory is each process's high-water mark (VmHWM): the server, and its fit
worker, which reads and fits the transitions. The targets (issue 25): ≤ 5 s for 10⁶, ≤ 1.5 s
for 200 000, server peak RSS ≤ 300 MB.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np
import psutil
from results import record  # a sibling script: run as python benchmarks/fit_scale.py
from serving import gyre_serve
from sqlalchemy import insert, inspect, make_url

from app.config import Settings
from app.learning.synthetic import paper_like_transitions
from app.storage.db import make_engine
from app.storage.migrate import upgrade
from app.storage.models import Run, TransitionRow
from app.storage.transition_blocks import seal_runs
from app.vision.features import FEATURE_NAMES

RUNS = 10
INSERT_BATCH = 50_000
TOKEN = "fit-scale-benchmark"
STARTUP_TIMEOUT_S = 180.0
FIT_TIMEOUT_S = 1800.0
# The UI's fit form as it first shows (frontend/src/views/models.ts).
FIT = {
    "alpha": 1.0,
    "n_states": 10,
    "method": "kmeans",
    "seeds": [0, 1, 2, 3, 4],
    "features": ["h_bar"],
}
TARGET_WALL_S = {"fifth": 1.5, "full": 5.0}
TARGET_SERVER_RSS_MB = 300.0


def seed_database(db_url: str, transitions: int) -> list[int]:
    """RUNS completed explorations holding `transitions` in all; their run ids."""
    engine = make_engine(db_url)
    if inspect(engine).get_table_names():
        raise SystemExit(f"fit_scale: {db_url} is not an empty database")
    upgrade(db_url, "sim")
    per_run = transitions // RUNS
    rng = np.random.default_rng(0)
    run_ids = []
    with engine.begin() as connection:
        for number in range(RUNS):
            actions = rng.integers(0, 2, per_run)
            synthetic = paper_like_transitions([actions], random_state=number)
            run_id = connection.execute(
                insert(Run).returning(Run.id),
                {
                    "rig": "sim",
                    "kind": "exploration",
                    "status": "completed",
                    "schedule": "random",
                    "params": {"schedule": "random", "revolutions": per_run, "p_a1": 0.5},
                    "revolutions_done": per_run,
                    "revolutions_planned": per_run,
                    "feature_names": list(FEATURE_NAMES),
                    "settle_h_bars": [],
                },
            ).scalar_one()
            run_ids.append(run_id)
            for start in range(0, per_run, INSERT_BATCH):
                connection.execute(
                    insert(TransitionRow), rows(run_id, synthetic, start, start + INSERT_BATCH)
                )
            seal_runs(connection, [run_id])
    engine.dispose()
    return run_ids


def rows(run_id: int, synthetic, start: int, stop: int) -> list[dict]:
    """Transition rows as the recorder writes them: H̄ first in every feature vector."""
    extras = [0.5, 1.0, 0.0, 0.0]  # h_std, phase_cos, phase_sin, h_slope; prev_action follows
    out = []
    for i in range(start, min(stop, len(synthetic))):
        h0, h1 = float(synthetic.start[i, 0]), float(synthetic.features[i, 0])
        action = int(synthetic.action[i])
        previous = float(synthetic.action[i - 1]) if i else 0.0
        out.append(
            {
                "run_id": run_id,
                "index": i,
                "action": f"a{action}",
                "cost": float(synthetic.cost[i]),
                "start_h_bar": h0,
                "h_bar": h1,
                "start_features": [h0, *extras, previous],
                "features": [h1, *extras, float(action)],
                "valid": True,
            }
        )
    return out


def high_water_mb(process: psutil.Process) -> float:
    """The process's peak resident memory so far (VmHWM), in MB."""
    for line in Path(f"/proc/{process.pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError(f"no VmHWM for pid {process.pid}")


def serve(db_url: str, port: int, cap: int):
    """`gyre serve` with the fit cap at `cap`."""
    environment = {"GYRE_DB_URL": db_url, "GYRE_MAX_FIT_TRANSITIONS": str(cap)}
    return gyre_serve(
        port, TOKEN, environment, timeout_s=FIT_TIMEOUT_S, startup_timeout_s=STARTUP_TIMEOUT_S
    )


def cpu_s(processes: list[psutil.Process]) -> float:
    """CPU seconds (user + system) the processes have used: on a loaded machine this, unlike the
    wall time, is what the work itself costs."""
    return sum(sum(process.cpu_times()[:2]) for process in processes)


def timed_fit(http: httpx.Client, server: psutil.Process, run_ids: list[int]) -> dict:
    """One POST /api/models: its wall and CPU time and the peak memory of server and fit worker."""
    processes = [server, *server.children(recursive=True)]  # the worker starts with the server
    cpu_before = cpu_s(processes)
    started = time.perf_counter()
    response = http.post("/api/models", json={"run_ids": run_ids, **FIT})
    wall_s = time.perf_counter() - started
    response.raise_for_status()
    worker = max(processes[1:], key=high_water_mb)
    figures = {
        "transitions": response.json()["transitions_used"],
        "wall_s": wall_s,
        "cpu_s": cpu_s(processes) - cpu_before,
        "server_peak_rss_mb": high_water_mb(server),
        "worker_peak_rss_mb": high_water_mb(worker),
    }
    print(
        f"POST /api/models, {figures['transitions']:,} transitions (the UI's settings): "
        f"{wall_s:.1f} s wall, {figures['cpu_s']:.1f} CPU s; peak RSS server "
        f"{figures['server_peak_rss_mb']:.0f} MB, fit worker "
        f"{figures['worker_peak_rss_mb']:.0f} MB; load {os.getloadavg()[0]:.2f}"
    )
    return figures


def main() -> tuple[str, dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--transitions", type=int, default=1_000_000)
    parser.add_argument("--db-url", help="an empty database (default: a new SQLite file)")
    parser.add_argument("--port", type=int, default=8767)
    args = parser.parse_args()
    db_url = args.db_url or (
        f"sqlite:///{Path(tempfile.mkdtemp(prefix='gyre-fit-scale-')) / 'gyre.db'}"
    )
    started = time.perf_counter()
    run_ids = seed_database(db_url, args.transitions)
    seed_s = time.perf_counter() - started
    print(f"seeded {args.transitions:,} transitions in {RUNS} runs: {seed_s:.1f} s")
    cap = max(args.transitions, Settings().max_fit_transitions)
    # A fresh server for each size, so each high-water mark is that fit's own.
    with serve(db_url, args.port, cap) as served:
        idle_mb = high_water_mb(served.process)
        fifth = timed_fit(served.http, served.process, run_ids[: RUNS // 5])
    with serve(db_url, args.port, cap) as served:
        full = timed_fit(served.http, served.process, run_ids)
    figures = {"fifth": fifth, "full": full}
    met = all(figures[size]["wall_s"] <= TARGET_WALL_S[size] for size in figures) and all(
        figures[size]["server_peak_rss_mb"] <= TARGET_SERVER_RSS_MB for size in figures
    )
    print(
        f"targets: ≤ {TARGET_WALL_S['full']} s for 10⁶, ≤ {TARGET_WALL_S['fifth']} s for "
        f"200 000, server peak RSS ≤ {TARGET_SERVER_RSS_MB:.0f} MB: {'met' if met else 'not met'}"
    )
    backend = make_url(db_url).get_backend_name()
    name = "fit_scale" if backend == "sqlite" else f"fit_scale_{backend}"
    return name, figures | {
        "database": backend,
        "fit": FIT,
        "seed_s": seed_s,
        "server_idle_peak_rss_mb": idle_mb,
        "targets": {"wall_s": TARGET_WALL_S, "server_peak_rss_mb": TARGET_SERVER_RSS_MB},
        "met": met,
    }


if __name__ == "__main__":
    record(*main())
