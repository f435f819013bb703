"""How fast a Gyre database grows: bytes per 1000 recorded revolutions, and per hour of rig time.

Records a random exploration of 1000 revolutions through the server (simulated rig, as fast as
possible) into a fresh SQLite file and measures the file.
Run: .venv/bin/python benchmarks/db_growth.py
"""

from __future__ import annotations

import math
import sqlite3
import tempfile
import time
from pathlib import Path

from fastapi.testclient import TestClient
from results import record  # a sibling script: run as python benchmarks/db_growth.py

from app.config import Settings
from app.main import create_app

REVOLUTIONS = 1000
REVOLUTION_S = 0.72
TOKEN = "db-growth-benchmark"


def database_bytes(path: Path) -> int:
    with sqlite3.connect(path) as connection:
        connection.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    return path.stat().st_size


def main() -> dict[str, float]:
    directory = Path(tempfile.mkdtemp(prefix="gyre-growth-"))
    path = directory / "gyre.db"
    settings = Settings(
        db_url=f"sqlite:///{path}",
        sim_speed=math.inf,
        token=TOKEN,
        frontend_dir=directory / "none",
        fit_warm_up=False,
    )
    headers = {"Authorization": f"Bearer {TOKEN}"}
    with TestClient(create_app(settings), base_url="http://127.0.0.1", headers=headers) as client:
        empty = database_bytes(path)
        body = {"schedule": "random", "revolutions": REVOLUTIONS, "p_a1": 0.5}
        run_id = client.post("/api/runs/exploration", json=body).json()["id"]
        while client.get(f"/api/runs/{run_id}").json()["status"] == "running":
            time.sleep(0.2)
        recorded = database_bytes(path)
    per_1000 = (recorded - empty) * 1000 / REVOLUTIONS
    per_hour = per_1000 * 3600 / REVOLUTION_S / 1000
    print(
        f"database growth: {per_1000 / 1e6:.2f} MB per 1000 revolutions (frames and transitions), "
        f"{per_hour / 1e6:.1f} MB per hour of rig time ({3600 / REVOLUTION_S:.0f} revolutions)"
    )
    return {"db_mb_per_1000_revolutions": per_1000 / 1e6, "db_mb_per_rig_hour": per_hour / 1e6}


if __name__ == "__main__":
    record("db_growth", main())
