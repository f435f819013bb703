"""Migration 0012: the videos table and the frames' place in them, up and down again, on SQLite
and PostgreSQL, with the rows recorded before kept."""

from __future__ import annotations

from pathlib import Path

import pytest
from alembic import command
from sqlalchemy import inspect, text

from app.storage.db import make_engine
from app.storage.migrate import alembic_config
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


pytestmark = pytest.mark.timeout(300)
