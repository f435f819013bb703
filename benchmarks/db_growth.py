"""How fast a Gyre database and its videos grow: bytes per 1000 recorded revolutions, and per
hour of rig time.

Records a random exploration of 1000 revolutions through the server (simulated rig at 20 times
real time, so that the video encoder keeps up on two cores) into a fresh SQLite file, with its
video (as shipped), and measures the file and the video (bytes per frame written, times the
frames of an hour).
Run: .venv/bin/python benchmarks/db_growth.py
"""

from __future__ import annotations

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
FRAMES_PER_HOUR = 3600 / 0.09
SIM_SPEED = 20.0
TOKEN = "db-growth-benchmark"
DATABASE_FILE = "gyre.db"


def database_bytes(path: Path) -> int:
    with sqlite3.connect(path) as connection:
        connection.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    return path.stat().st_size


def finished_video(client: TestClient, run_id: int) -> dict:
    """The run's video once the encoder has closed it (shortly after the run ends)."""
    while True:
        video = client.get(f"/api/runs/{run_id}").json()["video"]
        if video is not None and video["status"] != "recording":
            return video
        time.sleep(0.2)


def recording_server(directory: Path) -> tuple[Settings, TestClient]:
    """The server's settings on a fresh SQLite file in `directory` (its videos beside it), and a
    client of it signed in, to enter."""
    settings = Settings(
        db_url=f"sqlite:///{directory / DATABASE_FILE}",
        sim_speed=SIM_SPEED,
        video_dir=directory / "videos",
        token=TOKEN,
        frontend_dir=directory / "none",
        fit_warm_up=False,
    )
    headers = {"Authorization": f"Bearer {TOKEN}"}
    return settings, TestClient(create_app(settings), base_url="http://127.0.0.1", headers=headers)


def main() -> dict[str, float]:
    directory = Path(tempfile.mkdtemp(prefix="gyre-growth-"))
    path = directory / DATABASE_FILE
    _, server = recording_server(directory)
    with server as client:
        empty = database_bytes(path)
        body = {"schedule": "random", "revolutions": REVOLUTIONS, "p_a1": 0.5}
        run_id = client.post("/api/runs/exploration", json=body).json()["id"]
        video = finished_video(client, run_id)
        recorded = database_bytes(path)
    per_1000 = (recorded - empty) * 1000 / REVOLUTIONS
    per_hour = per_1000 * 3600 / REVOLUTION_S / 1000
    video_per_frame = video["bytes"] / video["frames"]
    video_per_hour = video_per_frame * FRAMES_PER_HOUR
    print(
        f"database growth: {per_1000 / 1e6:.2f} MB per 1000 revolutions (frames and transitions), "
        f"{per_hour / 1e6:.1f} MB per hour of rig time ({3600 / REVOLUTION_S:.0f} revolutions)"
    )
    print(
        f"video: {video_per_frame / 1e3:.2f} kB per frame ({video['width_px']}×"
        f"{video['height_px']}, {video['codec']}), {video_per_hour / 1e6:.0f} MB per hour of rig "
        f"time; {video['frames']} frames written, {video['dropped_frames']} dropped"
    )
    return {
        "db_mb_per_1000_revolutions": per_1000 / 1e6,
        "db_mb_per_rig_hour": per_hour / 1e6,
        "video_kb_per_frame": video_per_frame / 1e3,
        "video_mb_per_rig_hour": video_per_hour / 1e6,
        "video_frames": video["frames"],
        "video_dropped_frames": video["dropped_frames"],
    }


if __name__ == "__main__":
    record("db_growth", main())
