"""What exporting one run costs, in each of `gyre export`'s formats: the paper's exploration
(two runs of its probing schedule, 530 revolutions, 4240 frames) recorded with its video through
the server (simulated rig at 20 times real time, so that the encoder keeps up on two cores), then
written as Gyre's dataset (its video copied), as MCAP (every frame decoded and written as JPEG)
and as a LeRobot dataset (every frame decoded for the statistics, the video copied), each timed
on its own: wall and CPU time of this process, and the bytes written.
Run: .venv/bin/python benchmarks/export_speed.py
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from db_growth import finished_video, recording_server  # sibling scripts, run from benchmarks/
from results import record
from sqlalchemy.orm import Session

from app.config import Settings
from app.storage.datasets import export_dataset
from app.storage.db import make_engine, make_session_factory
from app.storage.lerobot_export import export_lerobot
from app.storage.mcap_export import export_mcap

Export = Callable[[Session, int, Path, Path], object]
FORMATS: dict[str, Export] = {
    "parquet": lambda session, run, out, videos: export_dataset(session, [run], out, videos),
    "mcap": lambda session, run, out, videos: export_mcap(session, run, out, videos),
    "lerobot": lambda session, run, out, videos: export_lerobot(session, [run], out, videos),
}


def recorded_run(directory: Path) -> tuple[Settings, int, int]:
    """A fresh database holding the paper's exploration and its video; (settings, run, frames)."""
    settings, server = recording_server(directory)
    with server as client:
        body = {"schedule": "paper", "runs": 2}
        run_id = client.post("/api/runs/exploration", json=body).json()["id"]
        video = finished_video(client, run_id)
        frames = client.get(f"/api/runs/{run_id}/frames", params={"limit": 1}).json()["total"]
    if video["status"] != "complete" or video["dropped_frames"]:
        raise SystemExit(f"the run's video is {video['status']}, {video['dropped_frames']} dropped")
    return settings, run_id, frames


def bytes_under(path: Path) -> int:
    return path.stat().st_size if path.is_file() else sum(p.stat().st_size for p in path.rglob("*"))


def main() -> dict[str, object]:
    directory = Path(tempfile.mkdtemp(prefix="gyre-export-"))
    settings, run_id, frames = recorded_run(directory)
    sessions = make_session_factory(make_engine(settings.db_url))
    figures: dict[str, object] = {"frames": frames}
    for name, write in FORMATS.items():
        out = directory / f"export-{name}" / ("run.mcap" if name == "mcap" else "")
        out.parent.mkdir(parents=True, exist_ok=True)
        with sessions() as session:
            wall, cpu = time.perf_counter(), time.process_time()
            write(session, run_id, out, settings.video_dir)
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        figures[name] = {
            "wall_s": round(wall, 2),
            "cpu_s": round(cpu, 2),
            "ms_per_frame": round(1000 * wall / frames, 2),
            "mb": round(bytes_under(out) / 1e6, 1),
        }
        print(
            f"{name}: {wall:.2f} s ({cpu:.2f} CPU-s) for {frames} frames, {figures[name]['mb']} MB"
        )
    return figures


if __name__ == "__main__":
    record("export_speed", main())
