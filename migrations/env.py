"""Alembic environment: the URL comes from the caller (app.storage.migrate) or GYRE_DB_URL."""

from __future__ import annotations

from alembic import context

from app.config import Settings
from app.storage.db import make_migration_engine
from app.storage.migrate import check_foreign_keys
from app.storage.models import Base

config = context.config
db_url = config.attributes.get("db_url") or Settings().db_url


def run_migrations_offline() -> None:
    context.configure(url=db_url, target_metadata=Base.metadata, render_as_batch=True)
    with context.begin_transaction():
        context.run_migrations()


def _migrate(connection) -> None:
    """Every revision in one transaction, committed only if no row is left without its parent
    (the migration engine makes SQLite's DDL transactional, which Alembic does not assume).
    A database already at its revision is not checked: the check reads every row."""
    context.configure(
        connection=connection,
        target_metadata=Base.metadata,
        render_as_batch=True,
        transactional_ddl=True,
    )
    with context.begin_transaction():
        before = context.get_context().get_current_heads()
        context.run_migrations()
        if context.get_context().get_current_heads() != before:
            check_foreign_keys(connection)


def run_migrations_online() -> None:
    """On the caller's connection (which may hold the migration lock, and must come from
    make_migration_engine), else on a new one."""
    connection = config.attributes.get("connection")
    if connection is not None:
        _migrate(connection)
        connection.commit()
        return
    engine = make_migration_engine(db_url)
    with engine.connect() as connection:
        _migrate(connection)
    engine.dispose()


if context.is_offline_mode():
    run_migrations_offline()
else:
    run_migrations_online()
