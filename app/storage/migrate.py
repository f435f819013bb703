"""Bring a database to the newest Alembic revision (run before serving)."""

from __future__ import annotations

from pathlib import Path

from alembic import command
from alembic.config import Config

import migrations

MIGRATIONS_DIR = Path(migrations.__file__).parent


def alembic_config(db_url: str) -> Config:
    """An Alembic config in code: the migrations shipped with the package, this database."""
    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS_DIR))
    config.attributes["db_url"] = db_url
    return config


def upgrade(db_url: str) -> None:
    command.upgrade(alembic_config(db_url), "head")
