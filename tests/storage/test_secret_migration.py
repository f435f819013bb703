"""Migration 0009: a camera password stored with runs recorded before redaction is removed."""

from __future__ import annotations

from pathlib import Path

from alembic import command

from app.storage.db import make_engine, make_session_factory
from app.storage.migrate import alembic_config, upgrade
from app.storage.models import Run


def test_stored_passwords_are_redacted_and_everything_else_kept(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'gyre.db'}"
    command.upgrade(alembic_config(url), "0008")
    provenance = {"rig_file": {"camera": {"source": "rtsp://admin:s3cret@cam/s", "fps": 30}}}
    factory = make_session_factory(make_engine(url))
    with factory.begin() as session:
        for reason in ("cannot open camera 'rtsp://admin:s3cret@cam/s'", "stopped", None):
            session.add(Run(kind="exploration", status="aborted", params={"k": 1}, reason=reason))
        session.add(Run(kind="control", status="aborted", params={}, provenance=provenance))
    upgrade(url)
    with factory() as session:
        runs = session.query(Run).order_by(Run.id).all()
        assert [run.reason for run in runs] == [
            "cannot open camera 'rtsp://admin:***@cam/s'",
            "stopped",
            None,
            None,
        ]
        assert runs[3].provenance == {
            "rig_file": {"camera": {"source": "rtsp://admin:***@cam/s", "fps": 30}}
        }
        assert runs[0].params == {"k": 1} and runs[0].provenance is None
