"""An SQLite database of an old revision with a run recorded (frames, transitions, a model and a
policy) upgrades to head with every row kept, although the table rebuilds drop tables that others
reference; an upgrade that cannot finish leaves it at the revision it started from."""

from __future__ import annotations

import sqlite3
from contextlib import closing
from pathlib import Path

import pytest
from alembic import command
from sqlalchemy import select

from app.storage.db import make_engine, make_session_factory
from app.storage.migrate import ForeignKeyViolation, alembic_config, upgrade
from app.storage.models import FrameRow, ModelRow, PolicyRow, RigSetting, Run, TransitionRow

CREATED = "2026-01-01 00:00:00"
# A row for each table, with every column any revision up to 0007 has (those a revision lacks
# are left out): a model, the active policy made of it, a run under it, its frame and transition.
ROWS = {
    "models": {
        "id": 1,
        "created_at": CREATED,
        "run_ids": "[1]",
        "rigs": '["sim"]',
        "alpha": 0.5,
        "n_states": 2,
        "method": "kmeans",
        "seeds": "[0]",
        "transitions_used": 1,
        "theta": 20.0,
        "r_hat": 1.5,
        "fit": '{"seed_models": []}',
    },
    "policies": {
        "id": 1,
        "rig": "sim",
        "kind": "model",
        "params": "{}",
        "model_id": 1,
        "active": 1,
        "created_at": CREATED,
        "label": "from model 1",
    },
    "runs": {
        "id": 1,
        "rig": "sim",
        "kind": "control",
        "status": "completed",
        "params": "{}",
        "policy_id": 1,
        "started_at": CREATED,
        "revolutions_done": 1,
        "feature_names": '["h_bar", "h_std"]',
    },
    "frames": {
        "run_id": 1,
        "index": 0,
        "revolution": 0,
        "t": 0.09,
        "h": 12.5,
        "ok": 1,
        "target_1": 127,
        "target_2": 130,
    },
    "transitions": {
        "run_id": 1,
        "index": 0,
        "action": "a1",
        "cost": 5.0,
        "start_h_bar": 10.0,
        "h_bar": 12.5,
        "start_features": "[10.0, 0.5]",
        "features": "[12.5, 0.5]",
        "valid": 1,
    },
    "rig_settings": {"rig": "sim", "key": "thresholds", "value": '{"ball": [1, 2]}'},
}


def sqlite(path: Path, statement: str) -> list[tuple]:
    """`statement`'s rows, run and committed on a connection of its own, foreign keys not
    enforced (sqlite3's default)."""
    with closing(sqlite3.connect(path)) as connection, connection:
        return connection.execute(statement).fetchall()


def database_at(tmp_path: Path, revision: str) -> tuple[str, Path]:
    """An SQLite database migrated to `revision` with ROWS in every table it has."""
    path = tmp_path / "gyre.db"
    url = f"sqlite:///{path}"
    command.upgrade(alembic_config(url), revision)
    with closing(sqlite3.connect(path)) as connection, connection:
        for table, row in ROWS.items():
            columns = [info[1] for info in connection.execute(f"PRAGMA table_info({table})")]
            if columns:
                kept = [column for column in row if column in columns]
                names = ", ".join(f'"{column}"' for column in kept)
                connection.execute(
                    f"INSERT INTO {table} ({names}) VALUES ({', '.join('?' * len(kept))})",
                    [row[column] for column in kept],
                )
    return url, path


@pytest.mark.parametrize("revision", ["0001", "0004", "0007"])
def test_a_database_with_a_recorded_run_upgrades_with_every_row_kept(
    tmp_path: Path, revision: str
) -> None:
    url, _ = database_at(tmp_path, revision)
    upgrade(url)
    engine = make_engine(url)
    try:
        with make_session_factory(engine)() as session:
            run = session.scalars(select(Run)).one()
            assert (run.policy_id, run.kind, run.feature_names) == (
                1,
                "control",
                ["h_bar", "h_std"],
            )
            policy = session.scalars(select(PolicyRow)).one()
            assert (policy.model_id, policy.active, policy.rig) == (1, True, "sim")
            model = session.scalars(select(ModelRow)).one()
            assert (model.theta, model.rigs) == (20.0, ["sim"])
            frame = session.scalars(select(FrameRow)).one()
            assert (frame.run_id, frame.h, frame.target_2) == (1, 12.5, 130)
            transition = session.scalars(select(TransitionRow)).one()
            assert (transition.run_id, transition.features) == (1, [12.5, 0.5])
            if revision >= "0002":
                assert session.scalars(select(RigSetting.value)).all() == [{"ball": [1, 2]}]
    finally:
        engine.dispose()


def test_an_upgrade_that_would_leave_a_row_without_its_parent_is_refused_and_rolled_back(
    tmp_path: Path,
) -> None:
    url, path = database_at(tmp_path, "0001")
    sqlite(path, "UPDATE frames SET run_id = 7")
    with pytest.raises(ForeignKeyViolation, match="frames row 1 refers to a missing runs row"):
        upgrade(url)
    assert sqlite(path, "SELECT version_num FROM alembic_version") == [("0001",)]
    columns = [info[1] for info in sqlite(path, "PRAGMA table_info(runs)")]
    assert "feature_names" not in columns and "rig" not in columns
    assert sqlite(path, "SELECT run_id, h FROM frames") == [(7, 12.5)]
    sqlite(path, "UPDATE frames SET run_id = 1")  # the frame's run put back, it upgrades
    upgrade(url)
    assert sqlite(path, "SELECT feature_names FROM runs") == [('["h_bar", "h_std"]',)]
    assert sqlite(path, "SELECT run_id, h FROM frames") == [(1, 12.5)]
