"""Bring a database to the newest Alembic revision (run before serving).

Of several servers starting together on one database exactly one migrates, and the others wait,
then find it at head: on PostgreSQL the upgrade holds an advisory lock, and on an SQLite file an
exclusive lock on a file beside it (SQLite's DDL is not transactional under Alembic, so two
upgrades at once would race on the version table).
"""

from __future__ import annotations

import fcntl
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from alembic import command
from alembic.config import Config
from sqlalchemy import func, inspect, make_url, select

import migrations
from app.storage.db import make_engine

MIGRATIONS_DIR = Path(migrations.__file__).parent
# pg_advisory_lock's key for "migrating Gyre's schema" (any constant shared by all servers).
MIGRATION_LOCK_KEY = 0x67797265


def alembic_config(db_url: str, rig_name: str = "sim") -> Config:
    """An Alembic config in code: the migrations shipped with the package, this database, and
    the rig that rows from before rigs existed are given to (the migrating server's)."""
    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS_DIR))
    config.attributes["db_url"] = db_url
    config.attributes["rig_name"] = rig_name
    return config


@contextmanager
def sqlite_file_lock(db_url: str) -> Iterator[None]:
    """Hold an exclusive lock on `DATABASE.migrate-lock` for an SQLite file (none in memory)."""
    url = make_url(db_url)
    if url.get_backend_name() != "sqlite" or not url.database or url.database == ":memory:":
        yield
        return
    lock_path = Path(url.database).with_name(Path(url.database).name + ".migrate-lock")
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    with lock_path.open("a") as lock_file:
        fcntl.flock(lock_file, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock_file, fcntl.LOCK_UN)


def has_schema(db_url: str) -> bool:
    """Whether the database holds Gyre's tables (an Alembic version), found without creating
    anything: an SQLite file that is not there is not made."""
    url = make_url(db_url)
    in_file = url.get_backend_name() == "sqlite" and url.database not in (None, "", ":memory:")
    if in_file and not Path(url.database).is_file():
        return False
    engine = make_engine(db_url)
    try:
        with engine.connect() as connection:
            return inspect(connection).has_table("alembic_version")
    finally:
        engine.dispose()


def upgrade(db_url: str, rig_name: str = "sim") -> None:
    config = alembic_config(db_url, rig_name)
    engine = make_engine(db_url)
    try:
        with sqlite_file_lock(db_url), engine.connect() as connection:
            postgres = connection.dialect.name == "postgresql"
            if postgres:
                connection.execute(select(func.pg_advisory_lock(MIGRATION_LOCK_KEY)))
                connection.commit()
            config.attributes["connection"] = connection
            command.upgrade(config, "head")
            if postgres:
                connection.execute(select(func.pg_advisory_unlock(MIGRATION_LOCK_KEY)))
                connection.commit()
    finally:
        engine.dispose()
