"""Migration 0012: the videos table and the frames' place in them, up and down again, on SQLite
and PostgreSQL, with the rows recorded before kept; 0013: a video's size past 2 GiB."""

from __future__ import annotations

from pathlib import Path

import pytest
from alembic import command
from sqlalchemy import inspect, text
from sqlalchemy.exc import DataError

from app.storage.db import make_engine, make_session_factory
from app.storage.migrate import alembic_config
from app.storage.models import VideoRow
from app.storage.video_recorder import VideoEnded
from tests.storage.postgres import postgres_url

FRAME = {
    "run_id": 1,
    "index": 0,
    "revolution": 0,
    "t": 0.5,
    "h": 12.5,
    "ok": True,
    "target_1": 127,
    "target_2": 130,
}


def frame_columns(url: str) -> set[str]:
    engine = make_engine(url)
    try:
        return {column["name"] for column in inspect(engine).get_columns("frames")}
    finally:
        engine.dispose()


def execute(url: str, statement: str, **values) -> list:
    engine = make_engine(url)
    try:
        with engine.begin() as connection:
            result = connection.execute(text(statement), values)
            return result.all() if result.returns_rows else []
    finally:
        engine.dispose()


def round_trip(url: str) -> None:
    config = alembic_config(url)
    command.upgrade(config, "0011")
    execute(
        url,
        "INSERT INTO runs (id, rig, kind, status, params, started_at, revolutions_done, "
        "feature_names, settle_h_bars) VALUES (1, 'sim', 'exploration', 'completed', '{}', "
        "'2026-12-01 00:00:00+00', 1, '[]', '[]')",
    )
    execute(
        url,
        'INSERT INTO frames (run_id, "index", revolution, t, h, ok, target_1, target_2) '
        "VALUES (:run_id, :index, :revolution, :t, :h, :ok, :target_1, :target_2)",
        **FRAME,
    )
    command.upgrade(config, "0012")
    assert "video_pts" in frame_columns(url)
    assert execute(url, "SELECT video_pts, h FROM frames") == [(None, 12.5)]  # kept, not in one
    execute(
        url,
        "INSERT INTO videos (run_id, path, status, codec, frame_period_s, lead_in_frames, "
        "frames, dropped_frames, bytes) VALUES (1, 'sim/run-1.mp4', 'complete', 'h264 yuv444p', "
        "0.09, 8, 9, 0, 1000)",
    )
    execute(url, "UPDATE frames SET video_pts = 8")
    command.downgrade(config, "0011")
    assert "video_pts" not in frame_columns(url)
    engine = make_engine(url)
    assert "videos" not in inspect(engine).get_table_names()
    engine.dispose()
    assert execute(url, "SELECT h, target_2 FROM frames") == [(12.5, 130)]
    command.upgrade(config, "head")
    assert execute(url, "SELECT count(*) FROM videos") == [(0,)]


def test_videos_migrate_up_and_down_on_sqlite(tmp_path: Path) -> None:
    round_trip(f"sqlite:///{tmp_path / 'gyre.db'}")


def test_videos_migrate_up_and_down_on_postgres() -> None:
    url = postgres_url("gyre_video_migration_test")
    command.downgrade(alembic_config(url), "base")
    try:
        round_trip(url)
    finally:
        command.downgrade(alembic_config(url), "base")


# A 14-hour control run's video: 218 MB an hour, 40 000 frames of 90 ms an hour.
LONG_VIDEO = VideoEnded(1, "complete", 8, 14 * 40_000, 0, 160, 120, 3_050_000_000)


def long_video_stored(url: str) -> None:
    """A database at 0012 with a run recording its video upgrades to head, keeping both, and
    then stores the end of a video past 2 GiB."""
    command.upgrade(alembic_config(url), "0012")
    execute(
        url,
        "INSERT INTO runs (id, rig, kind, status, params, started_at, revolutions_done, "
        "feature_names, settle_h_bars) VALUES (1, 'sim', 'control', 'running', '{}', "
        "'2026-12-01 00:00:00+00', 1, '[]', '[]')",
    )
    execute(
        url,
        "INSERT INTO videos (run_id, path, status, codec, frame_period_s, lead_in_frames, "
        "frames, dropped_frames, bytes) VALUES (1, 'sim/run-1.mp4', 'recording', "
        "'h264 yuv444p', 0.09, 8, 0, 0, 0)",
    )
    command.upgrade(alembic_config(url), "head")
    assert execute(
        url, "SELECT r.status, v.status FROM runs r JOIN videos v ON v.run_id = r.id"
    ) == [("running", "recording")]
    engine = make_engine(url)
    try:
        factory = make_session_factory(engine)
        with factory.begin() as session:
            LONG_VIDEO.write(session)
        with factory() as session:
            video = session.get(VideoRow, 1)
            assert (video.status, video.frames, video.bytes) == ("complete", 560_000, 3_050_000_000)
    finally:
        engine.dispose()


def test_a_video_past_2_gib_is_stored_on_sqlite(tmp_path: Path) -> None:
    long_video_stored(f"sqlite:///{tmp_path / 'gyre.db'}")


def test_a_video_past_2_gib_is_stored_on_postgres() -> None:
    """And downgrading is refused while it is there, the database left as it was."""
    url = postgres_url("gyre_video_bytes_test")
    emptied(url)
    try:
        long_video_stored(url)
        with pytest.raises(DataError, match="integer out of range"):
            command.downgrade(alembic_config(url), "0012")
        assert execute(url, "SELECT bytes FROM videos") == [(3_050_000_000,)]
    finally:
        emptied(url)


def emptied(url: str) -> None:
    """Downgraded to nothing (once its videos, which may be too large for 0012, are gone)."""
    engine = make_engine(url)
    try:
        if "videos" in inspect(engine).get_table_names():
            execute(url, "DELETE FROM videos")
    finally:
        engine.dispose()
    command.downgrade(alembic_config(url), "base")


pytestmark = pytest.mark.timeout(300)
