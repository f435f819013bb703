"""A dataset's run times are instants: exported in UTC from a PostgreSQL server whatever its
time zone, they import into SQLite (which keeps no offset) at the same instant. Needs
GYRE_TEST_POSTGRES_URL."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta
from pathlib import Path

from alembic import command
from sqlalchemy.engine import make_url

from app.storage.datasets import export_dataset, import_dataset
from app.storage.db import make_engine, make_session_factory
from app.storage.migrate import alembic_config, upgrade
from app.storage.models import Run
from tests.storage.postgres import postgres_url

STARTED = datetime(2026, 1, 15, 12, 0, tzinfo=UTC)


def test_a_run_exported_from_postgresql_in_berlin_imports_into_sqlite_at_the_same_instant(
    tmp_path: Path,
) -> None:
    url = postgres_url("gyre_dataset_times_test")  # outlives the test: emptied first
    command.downgrade(alembic_config(url), "base")
    upgrade(url)
    berlin = make_url(url).update_query_dict({"options": "-c timezone=Europe/Berlin"})
    engine = make_engine(berlin.render_as_string(hide_password=False))
    try:
        with make_session_factory(engine).begin() as session:
            run = Run(kind="exploration", status="completed", params={}, started_at=STARTED)
            run.ended_at = STARTED + timedelta(minutes=5)
            session.add(run)
            session.flush()
            run_id = run.id
        with make_session_factory(engine)() as session:
            assert session.get(Run, run_id).started_at.utcoffset() == timedelta(hours=1)
            manifest = export_dataset(session, [run_id], tmp_path / "dataset")
    finally:
        engine.dispose()
    exported = manifest["runs"][0]
    assert (exported["started_at"], exported["ended_at"]) == (
        "2026-01-15T12:00:00+00:00",
        "2026-01-15T12:05:00+00:00",
    )
    sqlite = make_engine(f"sqlite:///{tmp_path / 'gyre.db'}")
    upgrade(str(sqlite.url))
    with make_session_factory(sqlite).begin() as session:
        new_id = import_dataset(session, tmp_path / "dataset", tmp_path / "videos")[run_id]
    with make_session_factory(sqlite)() as session:
        imported = session.get(Run, new_id)
        # SQLite hands back the UTC time, naive (app.api.schemas reads it as UTC)
        assert imported.started_at == STARTED.replace(tzinfo=None)
        assert imported.ended_at == STARTED.replace(tzinfo=None) + timedelta(minutes=5)
    sqlite.dispose()
