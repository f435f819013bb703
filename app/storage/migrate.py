"""Bring a database to the newest Alembic revision (run before serving).

Of several servers starting together on one database exactly one migrates, and the others wait,
then find it at head: on PostgreSQL the upgrade holds an advisory lock, and on an SQLite file an
exclusive lock on a file beside it (two upgrades at once would each read the version table before
either wrote it).

The whole upgrade is one transaction, on SQLite too: one revision that fails leaves the database at
the revision it started from, not half-way through it. On SQLite foreign keys are not enforced
while it runs (its table rebuilds drop tables others reference) and are checked before it commits.
"""

from __future__ import annotations

import fcntl
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from alembic import command
from alembic.config import Config
from sqlalchemy import Connection, func, inspect, make_url, select

import migrations
from app.storage.db import make_engine, make_migration_engine

MIGRATIONS_DIR = Path(migrations.__file__).parent
# pg_advisory_lock's key for "migrating Gyre's schema" (any constant shared by all servers).
MIGRATION_LOCK_KEY = 0x67797265
# The violations an error names; it says how many there are in all.
VIOLATIONS_NAMED = 5


class ForeignKeyViolation(RuntimeError):
    """The upgrade would leave rows whose parent row is missing; it is rolled back."""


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


def check_foreign_keys(connection: Connection) -> None:
    """Raise ForeignKeyViolation if an SQLite database has a row whose parent row is missing
    (SQLite did not enforce them during the upgrade); on other databases they always were."""
    if connection.dialect.name != "sqlite":
        return
    violations = connection.exec_driver_sql("PRAGMA foreign_key_check").all()
    if violations:
        named = "; ".join(
            f"{table} row {rowid} refers to a missing {parent} row"
            for table, rowid, parent, _ in violations[:VIOLATIONS_NAMED]
        )
        raise ForeignKeyViolation(
            f"the database was not upgraded: {len(violations)} rows refer to missing rows ({named})"
        )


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
    engine = make_migration_engine(db_url)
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
