"""Engines and sessions: SQLite in WAL mode with a busy timeout, or any other SQLAlchemy URL; the
recording path's own engine; the migrations' engine; the database's clock; which write errors are
worth retrying."""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path

from sqlalchemy import Connection, Engine, create_engine, event, func, select
from sqlalchemy.engine import URL, make_url
from sqlalchemy.exc import (
    ArgumentError,
    DataError,
    DBAPIError,
    IntegrityError,
    NoSuchModuleError,
    NotSupportedError,
    ProgrammingError,
    SQLAlchemyError,
)
from sqlalchemy.orm import Session, sessionmaker

SQLITE_BUSY_TIMEOUT_MS = 5000
# The recorder and the lease heartbeat each use one connection at a time: a pool of two that
# only they draw from never makes either wait, whatever the requests hold.
RECORDING_POOL_SIZE = 2
# Errors that say the database refused this very statement (a constraint, a value, the SQL):
# retrying the same record cannot help.
REJECTED = (IntegrityError, DataError, ProgrammingError, NotSupportedError)
# What to name instead of a backend whose default driver is missing: Gyre's PostgreSQL driver.
DRIVER_HINTS = {"postgresql": "; name the one Gyre uses: postgresql+psycopg2://…"}


def _sqlite_pragmas(dbapi_connection, _record) -> None:
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
    # WAL + NORMAL survives a killed process; only a power cut can lose the last commits.
    cursor.execute("PRAGMA synchronous=NORMAL")
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.close()


class DatabaseUrlError(ValueError):
    """A URL this installation cannot open a database by; the message says why."""


def database_url(db_url: str) -> URL:
    """`db_url` parsed; DatabaseUrlError if it is not an SQLAlchemy URL."""
    try:
        return make_url(db_url)
    except ArgumentError:
        raise DatabaseUrlError(
            "not an SQLAlchemy database URL (sqlite:///PATH, "
            "postgresql+psycopg2://USER:PASSWORD@HOST/DATABASE)"
        ) from None


def make_engine(db_url: str, **pool: int) -> Engine:
    """An engine for `db_url` (`pool`: pool_size, max_overflow, …); for an SQLite file, its
    directory is created first. DatabaseUrlError for a URL that is none, names no database
    SQLAlchemy knows, or a driver that is not installed."""
    url = database_url(db_url)
    try:
        url.get_dialect().import_dbapi()
    except NoSuchModuleError:
        raise DatabaseUrlError(f"{url.drivername}:// is no database SQLAlchemy knows") from None
    except ImportError as missing:
        hint = DRIVER_HINTS.get(url.get_backend_name(), "")
        raise DatabaseUrlError(
            f"{url.drivername}:// needs the Python module {missing.name!r}, which is not "
            f"installed{hint}"
        ) from None
    if url.get_backend_name() != "sqlite":
        return create_engine(url, pool_pre_ping=True, **pool)
    if url.database and url.database != ":memory:":
        Path(url.database).parent.mkdir(parents=True, exist_ok=True)
    else:
        pool = {}  # one in-memory database per connection: no pool to size
    engine = create_engine(url, connect_args={"check_same_thread": False}, **pool)
    event.listen(engine, "connect", _sqlite_pragmas)
    return engine


def make_recording_engine(db_url: str) -> Engine:
    """The engine of the recorder and the lease heartbeat, apart from the requests' engine, so
    that no request (a fit holding its session, a burst of reads) can take their connections."""
    return make_engine(db_url, pool_size=RECORDING_POOL_SIZE, max_overflow=0)


def _sqlite_migration_pragmas(dbapi_connection, _record) -> None:
    # Outside any transaction, where SQLite heeds it: a table rebuild drops the table the others
    # reference. Then the driver's own transaction handling off, which never begins one for DDL.
    dbapi_connection.execute("PRAGMA foreign_keys=OFF")
    dbapi_connection.isolation_level = None


def _sqlite_begin(connection: Connection) -> None:
    connection.exec_driver_sql("BEGIN")


def make_migration_engine(db_url: str) -> Engine:
    """An engine for Alembic: on SQLite, foreign keys are not enforced (the caller checks them
    before committing) and each transaction is a real BEGIN, so that DDL is transactional too
    and a failed upgrade is rolled back whole."""
    engine = make_engine(db_url)
    if engine.dialect.name == "sqlite":
        event.listen(engine, "connect", _sqlite_migration_pragmas)
        event.listen(engine, "begin", _sqlite_begin)
    return engine


def make_session_factory(engine: Engine) -> sessionmaker:
    return sessionmaker(engine, expire_on_commit=False)


def database_now(session: Session) -> datetime:
    """The database server's clock (UTC), which every server sharing the database agrees on,
    unlike their own clocks."""
    dialect = session.get_bind().dialect.name
    if dialect == "sqlite":  # CURRENT_TIMESTAMP has whole seconds only
        text = session.scalar(select(func.strftime("%Y-%m-%d %H:%M:%f", "now")))
        return datetime.fromisoformat(text).replace(tzinfo=UTC)
    clock = func.now() if dialect == "postgresql" else func.current_timestamp()
    now = session.scalar(select(clock))
    return now.astimezone(UTC) if now.tzinfo is not None else now.replace(tzinfo=UTC)


def is_transient(error: BaseException) -> bool:
    """A write failure that may pass: a pool timeout, a lock, a lost connection, a server
    restarting, a read-only or full disk. The database's rejections of the statement itself
    (integrity, data, SQL) and errors outside the database are not."""
    if isinstance(error, DBAPIError) and error.connection_invalidated:
        return True
    return isinstance(error, SQLAlchemyError) and not isinstance(error, REJECTED)


def cause(error: BaseException) -> str:
    """The first line of the driver's message for a database error (not the SQL and its
    parameters), or of the error itself."""
    reason = error.orig if isinstance(error, DBAPIError) and error.orig is not None else error
    lines = str(reason).strip().splitlines()
    return lines[0] if lines else type(reason).__name__
