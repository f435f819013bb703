"""The real PostgreSQL failing under a recording server: its backends terminated and its cluster
restarted during an exploration lose no revolution and stop nothing; an outage past the give-up
time e-stops the rig naming why, and loses nothing either.

Needs GYRE_TEST_POSTGRES_URL and root (pg_ctlcluster, as in CI: .ci/postgres.sh). It restarts the
cluster once, which other databases on it notice for a couple of seconds.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from sqlalchemy import Connection, func, select, text
from sqlalchemy.engine import make_url

from app.storage.db import make_engine
from app.storage.models import FrameRow, Run, TransitionRow
from tests.service.server import Server, running_server
from tests.storage.postgres import POSTGRES_URL, postgres_url
from tests.waiting import wait_until

pytestmark = [pytest.mark.slow, pytest.mark.timeout(600)]

DATABASE = "gyre_store_test"
RIG = "pg-faults"
SIM_SPEED = 10.0  # a revolution each 72 ms
GIVE_UP_S = 10.0
FRAMES_PER_REVOLUTION = 8
TERMINATE = text(
    "SELECT pg_terminate_backend(pid) FROM pg_stat_activity "
    "WHERE datname = :database AND pid <> pg_backend_pid()"
)


@pytest.fixture
def db_url() -> str:
    if os.geteuid() != 0 or shutil.which("pg_ctlcluster") is None:
        pytest.skip("restarting the PostgreSQL cluster needs root and pg_ctlcluster (as in CI)")
    url = postgres_url(DATABASE)
    if url == POSTGRES_URL:
        pytest.skip(f"no database {DATABASE!r} of the test's own could be created")
    return url


def database_of(db_url: str) -> str:
    """The name of the test's own database (tests.storage.postgres prefixes it)."""
    return make_url(db_url).database


@contextmanager
def owner() -> Iterator[Connection]:
    """The test role's connection to another database of the cluster: it outlives what it does
    to the server's database (terminate its backends, refuse its connections)."""
    engine = make_engine(POSTGRES_URL)
    try:
        with engine.connect().execution_options(isolation_level="AUTOCOMMIT") as connection:
            yield connection
    finally:
        engine.dispose()


def restart_cluster(db_url: str) -> None:
    """`pg_ctlcluster VERSION NAME restart` of the cluster listening on the URL's port."""
    port = str(make_url(db_url).port or 5432)
    listing = subprocess.run(
        ["pg_lsclusters", "--no-header"], capture_output=True, text=True, check=True
    )
    version, name = next(
        line.split()[:2] for line in listing.stdout.splitlines() if line.split()[2] == port
    )
    subprocess.run(["pg_ctlcluster", version, name, "restart"], check=True, timeout=120)


def explore(server: Server, revolutions: int) -> int:
    body = {"schedule": "plan", "plan": f"a1*{revolutions}"}
    response = server.http.post("/api/runs/exploration", json=body)
    assert response.status_code == 201, response.text
    return response.json()["id"]


def rig_of(server: Server) -> dict:
    """GET /api/rig, which never waits on the database."""
    return server.http.get("/api/rig", timeout=5.0).json()


def looped(server: Server, run_id: int, revolutions: int) -> dict:
    """Wait until the loop has done that many revolutions of the run (in the server's memory)."""
    return wait_until(
        lambda: rig_of(server),
        lambda rig: rig["run"] is None or rig["run"]["revolutions_done"] >= revolutions,
        f"{revolutions} revolutions of run {run_id}",
        timeout_s=120,
        interval_s=0.05,
    )


def stored(db_url: str, run_id: int) -> tuple[Run, list[int], int]:
    """The run as the database has it: its row, its transitions' indices, its frames."""
    engine = make_engine(db_url)
    try:
        with engine.connect() as connection:
            run = connection.execute(select(Run).where(Run.id == run_id)).one()
            indices = connection.scalars(
                select(TransitionRow.index)
                .where(TransitionRow.run_id == run_id)
                .order_by(TransitionRow.index)
            ).all()
            frames = connection.scalar(select(func.count()).where(FrameRow.run_id == run_id))
    finally:
        engine.dispose()
    return run, list(indices), frames


def ended(db_url: str, run_id: int) -> Run:
    return wait_until(
        lambda: stored(db_url, run_id)[0],
        lambda run: run.status != "running",
        f"the end of run {run_id} to be stored",
        timeout_s=180,
        interval_s=0.2,
    )


def test_terminated_backends_and_a_restart_lose_nothing_and_a_long_outage_estops(
    db_url: str, tmp_path: Path
) -> None:
    env = {"GYRE_RIG_NAME": RIG, "GYRE_RECORD_GIVE_UP_S": str(GIVE_UP_S)}
    with running_server(db_url, SIM_SPEED, tmp_path / "server.log", env) as server:
        # Within the give-up time: the run goes on and every revolution is stored.
        planned = 250
        run_id = explore(server, planned)
        looped(server, run_id, 20)
        with owner() as connection:
            terminated = connection.execute(TERMINATE, {"database": database_of(db_url)}).all()
            assert terminated, "no backend of the server's"
        looped(server, run_id, 60)
        restart_cluster(db_url)
        wait_until(
            lambda: rig_of(server),
            lambda rig: rig["run"] is None,
            "the run to end",
            timeout_s=120,
            interval_s=0.1,
        )
        run = ended(db_url, run_id)
        _, indices, frames = stored(db_url, run_id)
        rig = rig_of(server)
        assert (run.status, run.reason) == ("completed", None), run.reason
        assert run.revolutions_done == planned and indices == list(range(planned))
        assert frames == FRAMES_PER_REVOLUTION * planned
        assert rig["mode"] == "idle" and rig["estop_reason"] is None and not rig["faults"]
        assert rig["stats"]["recorder_spill"] is None

        # Past the give-up time: no connection at all for longer; e-stop, and still no loss.
        run_id = explore(server, 100_000)
        seen = looped(server, run_id, 10)["run"]["revolutions_done"]
        with owner() as connection:
            connection.execute(
                text(f'ALTER DATABASE "{database_of(db_url)}" ALLOW_CONNECTIONS false')
            )
            try:
                connection.execute(TERMINATE, {"database": database_of(db_url)})
                cut_at = time.monotonic()
                rig = wait_until(
                    lambda: rig_of(server),
                    lambda rig: rig["mode"] == "estop",
                    "the rig to stop when it cannot record",
                    timeout_s=120,
                    interval_s=0.1,
                )
                stopped_after_s = time.monotonic() - cut_at
            finally:
                connection.execute(
                    text(f'ALTER DATABASE "{database_of(db_url)}" ALLOW_CONNECTIONS true')
                )
        reason = rig["estop_reason"]
        assert stopped_after_s >= GIVE_UP_S, (stopped_after_s, reason)
        assert reason.startswith("cannot record: ") and "writes failing for" in reason, reason
        assert "connection" in reason, reason
        run = ended(db_url, run_id)
        _, indices, frames = stored(db_url, run_id)
        assert run.status == "failed" and run.reason == reason
        assert indices == list(range(run.revolutions_done)) and len(indices) >= seen
        assert frames == FRAMES_PER_REVOLUTION * len(indices)
        wait_until(
            lambda: rig_of(server),
            lambda rig: rig["stats"]["recorder_backlog"] == 0,
            "the backlog to be written",
            timeout_s=60,
        )
        assert server.http.post("/api/rig/reset").json()["mode"] == "idle"
