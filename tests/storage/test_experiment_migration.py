"""Migration 0010: the experiments table comes with the upgrade and goes with the downgrade,
leaving every other table and its rows as they were. On SQLite, and on PostgreSQL when
GYRE_TEST_POSTGRES_URL is set."""

from __future__ import annotations

from pathlib import Path

import pytest
from alembic import command
from sqlalchemy import inspect, select

from app.storage.db import make_engine, make_session_factory
from app.storage.migrate import alembic_config, upgrade
from app.storage.models import ExperimentRow, Run
from tests.storage.postgres import postgres_url


@pytest.fixture(params=["sqlite", "postgresql"])
def db_url(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'gyre.db'}"
    url = postgres_url("gyre_experiment_migration_test")  # outlives the test: emptied first
    command.downgrade(alembic_config(url), "base")
    return url


def test_the_experiments_table_is_upgraded_in_and_downgraded_out(db_url: str) -> None:
    upgrade(db_url)
    engine = make_engine(db_url)
    factory = make_session_factory(engine)
    try:
        with factory.begin() as session:
            session.add(Run(kind="exploration", status="completed", params={"k": 1}))
            session.add(
                ExperimentRow(rig="sim", status="done", size="quick", seed=3, settings={"runs": 1})
            )
        with factory() as session:
            stored = session.scalars(select(ExperimentRow)).one()
            assert (stored.stage, stored.done, stored.stages, stored.results) == (
                "queued",
                0,
                [],
                {},
            )
            assert stored.model_ids == [] and stored.created_at is not None
        indexes = {index["name"] for index in inspect(engine).get_indexes("experiments")}
        assert {"ix_experiments_rig", "ix_experiments_status"} <= indexes

        command.downgrade(alembic_config(db_url), "0009")
        engine.dispose()
        assert "experiments" not in inspect(engine).get_table_names()
        with factory() as session:
            assert session.scalars(select(Run.params)).all() == [{"k": 1}]

        upgrade(db_url)
        engine.dispose()
        with factory() as session:
            assert session.scalars(select(ExperimentRow)).all() == []
    finally:
        engine.dispose()
