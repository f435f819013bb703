#!/usr/bin/env bash
# Install and start Debian's PostgreSQL, create the test user and database, print the URL.
# Usage: export GYRE_TEST_POSTGRES_URL="$(.ci/postgres.sh)"   (needs root, as in CI)
# GYRE_CI_DATABASE names the database (default gyre_test): two checkouts' suites on one server
# each get their own, and the tests name theirs after it (tests/storage/postgres.py).
set -euo pipefail
database="${GYRE_CI_DATABASE:-gyre_test}"

if ! command -v pg_ctlcluster >/dev/null; then
    apt-get update -qq >&2
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq postgresql >&2
fi
version="$(ls /etc/postgresql 2>/dev/null | sort -V | tail -n 1)"
if [ -z "$version" ]; then
    version="$(ls /usr/lib/postgresql | sort -V | tail -n 1)"
    pg_createcluster "$version" main >&2
fi
if ! pg_ctlcluster "$version" main status >/dev/null 2>&1; then
    pg_ctlcluster "$version" main start >&2
fi
port="$(pg_lsclusters --no-header | awk -v v="$version" '$1 == v && $2 == "main" {print $3}')"

as_postgres() { su postgres -c "psql --port $port -v ON_ERROR_STOP=1 -qtAc \"$1\""; }
if [ "$(as_postgres "SELECT 1 FROM pg_roles WHERE rolname = 'gyre'")" != "1" ]; then
    as_postgres "CREATE ROLE gyre LOGIN PASSWORD 'gyre'" >&2
fi
if [ "$(as_postgres "SELECT 1 FROM pg_database WHERE datname = '$database'")" != "1" ]; then
    as_postgres "CREATE DATABASE $database OWNER gyre" >&2
fi
echo "postgresql+psycopg2://gyre:gyre@127.0.0.1:${port}/$database"
