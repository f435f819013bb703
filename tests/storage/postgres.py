"""A PostgreSQL database of these tests' own on the server GYRE_TEST_POSTGRES_URL names (see
.ci/postgres.sh), so that they neither see nor disturb the database other tests migrate. Its name
starts with the URL's database, so checkouts given different URLs on one server (two branches'
suites at once) never migrate each other's databases."""

from __future__ import annotations

import os
import subprocess

import pytest
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url
from sqlalchemy.exc import OperationalError

POSTGRES_URL = os.environ.get("GYRE_TEST_POSTGRES_URL")


def postgres_url(database: str) -> str:
    """The URL of `database` (its name prefixed with the URL's database) on the test server,
    created (owned by the test role) if missing: by the role itself where it may, else as the
    postgres superuser (root, as in CI). Skips without GYRE_TEST_POSTGRES_URL; the URL's own
    database where neither can create one."""
    if not POSTGRES_URL:
        pytest.skip("GYRE_TEST_POSTGRES_URL is not set: no PostgreSQL server (see .ci/postgres.sh)")
    url = make_url(POSTGRES_URL)
    wanted = url.set(database=f"{url.database}_{database}")
    if _exists(wanted) or _create(url, wanted.database):
        return wanted.render_as_string(hide_password=False)
    return POSTGRES_URL


def _exists(url) -> bool:
    engine = create_engine(url)
    try:
        with engine.connect():
            return True
    except OperationalError:
        return False
    finally:
        engine.dispose()


def _create(url, database: str) -> bool:
    statement = f'CREATE DATABASE "{database}" OWNER "{url.username}"'
    engine = create_engine(url, isolation_level="AUTOCOMMIT")
    try:
        with engine.connect() as connection:
            connection.execute(text(statement))
            return True
    except Exception:  # no CREATEDB: try the superuser
        pass
    finally:
        engine.dispose()
    if os.geteuid() != 0:
        return False
    psql = f"psql --port {url.port or 5432} -v ON_ERROR_STOP=1 -qc '{statement}'"
    done = subprocess.run(["su", "postgres", "-c", psql], capture_output=True, check=False)
    return done.returncode == 0
