"""Fits through the API: POST /api/models on the paper's exploration, the first call included.

    .venv/bin/python benchmarks/api_fit.py [--calls 20]

Records the paper's exploration (two runs of a1^k a0^k a1^k a0^10, k = 1…10: 530 revolutions)
through a server, then starts `gyre serve` afresh and, as soon as it answers, makes `--calls`
fits of N_s = 10, 5 seeds, α = 1. Once with the fit worker warmed at start-up (the default),
once with GYRE_FIT_WARM_UP=false for comparison, each with the seconds until the server answered.
Target: every call ≤ 0.5 s wall.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from results import record  # a sibling script: run as python benchmarks/api_fit.py
from serving import gyre_serve

TARGET_S = 0.5
TOKEN = "api-fit-benchmark"


def serve(db_url: str, port: int, sim_speed: float, warm_up: bool):
    environment = {
        "GYRE_DB_URL": db_url,
        "GYRE_SIM_SPEED": str(sim_speed),
        "GYRE_FIT_WARM_UP": str(warm_up).lower(),
    }
    return gyre_serve(port, TOKEN, environment)


def record_exploration(db_url: str, port: int) -> int:
    with serve(db_url, port, sim_speed=1000.0, warm_up=False) as served:
        http = served.http
        run = http.post("/api/runs/exploration", json={"schedule": "paper"}).json()
        while http.get(f"/api/runs/{run['id']}").json()["status"] == "running":
            time.sleep(0.2)
        return run["id"]


def timed_fits(
    db_url: str, port: int, run_id: int, calls: int, warm_up: bool
) -> tuple[list[float], float]:
    """Each call's seconds, and the seconds the server took to start."""
    body = {"run_ids": [run_id], "alpha": 1.0, "n_states": 10, "seeds": [0, 1, 2, 3, 4]}
    seconds = []
    with serve(db_url, port, sim_speed=1.0, warm_up=warm_up) as served:
        start_s = served.start_s
        for _ in range(calls):
            started = time.perf_counter()
            response = served.http.post("/api/models", json=body)
            seconds.append(time.perf_counter() - started)
            response.raise_for_status()
        transitions = response.json()["transitions_used"]
    print(
        f"POST /api/models ({transitions} transitions, N_s = 10, 5 seeds), warm-up "
        f"{'on' if warm_up else 'off'}: started in {start_s:.2f} s; first {seconds[0]:.3f} s, p50 "
        f"{statistics.median(seconds):.3f} s, max {max(seconds):.3f} s over {calls} calls"
    )
    return seconds, start_s


def main() -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=20)
    parser.add_argument("--port", type=int, default=8766)
    args = parser.parse_args()
    db_url = f"sqlite:///{Path(tempfile.mkdtemp(prefix='gyre-api-fit-')) / 'gyre.db'}"
    run_id = record_exploration(db_url, args.port)
    cold, cold_start_s = timed_fits(db_url, args.port, run_id, args.calls, warm_up=False)
    warm, warm_start_s = timed_fits(db_url, args.port, run_id, args.calls, warm_up=True)
    figures = {
        "calls": args.calls,
        "first_s": warm[0],
        "p50_s": statistics.median(warm),
        "max_s": max(warm),
        "first_without_warm_up_s": cold[0],
        "p50_without_warm_up_s": statistics.median(cold),
        "start_s": warm_start_s,
        "start_without_warm_up_s": cold_start_s,
        "met": max(warm) <= TARGET_S,
    }
    print(
        f"target (every call ≤ {TARGET_S} s, the first included): "
        f"{'met' if figures['met'] else 'NOT met'}"
    )
    return figures


if __name__ == "__main__":
    record("api_fit", main())
