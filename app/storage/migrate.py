"""Bring a database to the newest Alembic revision (run before serving).

On PostgreSQL the upgrade holds an advisory lock, so that of several servers starting together
on one database exactly one migrates and the others wait, then find it at head.
"""

from __future__ import annotations

from pathlib import Path

from alembic import command
from alembic.config import Config
from sqlalchemy import func, select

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


def upgrade(db_url: str, rig_name: str = "sim") -> None:
    config = alembic_config(db_url, rig_name)
    engine = make_engine(db_url)
    try:
        with engine.connect() as connection:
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
