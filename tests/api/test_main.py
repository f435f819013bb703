"""The app's start-up: migrations, interrupted runs, the UI's static files, the rig setting."""

from __future__ import annotations

import gc
from pathlib import Path

import pytest
import typer
import uvicorn
from sqlalchemy import inspect
from typer.testing import CliRunner

from app.commands.serve import serve, serve_settings
from app.config import Settings
from app.main import create_app
from app.storage.db import make_engine, make_session_factory
from app.storage.migrate import upgrade
from app.storage.models import Run, VideoRow
from tests.api.utils import operator_client

TABLES = {
    "runs",
    "frames",
    "transitions",
    "transition_blocks",
    "models",
    "policies",
    "rig_settings",
    "rig_leases",
    "imported_datasets",
    "experiments",
    "videos",
    "alembic_version",
}


def test_migrations_create_every_table(settings: Settings) -> None:
    upgrade(settings.db_url)
    engine = make_engine(settings.db_url)
    assert set(inspect(engine).get_table_names()) == TABLES
    with engine.connect() as connection:
        assert connection.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
    engine.dispose()


def test_runs_left_running_are_marked_aborted(settings: Settings) -> None:
    """And their videos, left being written, interrupted (readable up to the last fragment)."""
    upgrade(settings.db_url)
    engine = make_engine(settings.db_url)
    with make_session_factory(engine).begin() as session:
        session.add(Run(kind="exploration", status="running", params={}, revolutions_done=3))
        session.flush()
        video = {"path": "sim/run-1.mp4", "codec": "h264 yuv444p", "frame_period_s": 0.09}
        session.add(VideoRow(run_id=1, status="recording", **video))
    engine.dispose()
    with operator_client(create_app(settings)) as client:
        run = client.get("/api/runs/1").json()
    assert run["status"] == "aborted" and run["revolutions_done"] == 3 and run["ended_at"]
    assert run["video"]["status"] == "interrupted"


def test_the_ui_is_served_when_built(settings: Settings, tmp_path: Path) -> None:
    dist = tmp_path / "dist"
    dist.mkdir()
    (dist / "index.html").write_text("<title>Gyre</title>")
    with operator_client(create_app(settings.model_copy(update={"frontend_dir": dist}))) as client:
        assert "Gyre" in client.get("/").text
        assert client.get("/api/rig").status_code == 200


def test_a_rig_file_is_not_supported_yet(settings: Settings) -> None:
    app = create_app(settings.model_copy(update={"rig": "lab.toml"}))
    with pytest.raises(ValueError, match=r"lab\.toml"), operator_client(app):
        pass


def test_the_data_directory_is_created(tmp_path: Path) -> None:
    db = tmp_path / "data" / "gyre.db"
    make_engine(f"sqlite:///{db}").dispose()
    assert db.parent.is_dir()


def test_serve_flags_override_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("GYRE_PORT", "9000")
    monkeypatch.setenv("GYRE_SIM_SPEED", "4")
    settings = serve_settings(host=None, port=None, rig=None, db_url="sqlite:///x.db", sim_speed=8)
    assert (settings.port, settings.sim_speed, settings.db_url) == (9000, 8.0, "sqlite:///x.db")


def test_serve_runs_uvicorn_with_the_flags(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    calls = []
    monkeypatch.setattr(uvicorn, "run", lambda app, **options: calls.append((app, options)))
    command = typer.Typer()
    command.command()(serve)
    db = f"sqlite:///{tmp_path / 'x.db'}"
    result = CliRunner().invoke(command, ["--port", "8123", "--db", db, "--sim-speed", "3"])
    assert result.exit_code == 0, result.output
    app, options = calls[0]
    assert options["port"] == 8123 and options["host"] == "127.0.0.1"
    assert app.state.settings.db_url == db and app.state.settings.sim_speed == 3.0


def test_what_start_up_made_skips_full_collections_while_serving_and_is_freed_after(
    settings: Settings,
) -> None:
    """A full collection over it paused every thread, the control loop's too, for 270 ms."""
    with operator_client(create_app(settings)) as client:
        assert client.get("/api/rig").status_code == 200
        assert gc.get_freeze_count() > 0
    assert gc.get_freeze_count() == 0
