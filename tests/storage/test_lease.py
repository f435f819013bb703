"""A rig's lease: one live holder, taken over only once expired, by the database's clock
whatever the servers' clocks say; stale runs closed per rig. On SQLite, and on PostgreSQL when
GYRE_TEST_POSTGRES_URL is set."""

from __future__ import annotations

import os
import subprocess
import sys
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
import time_machine
from alembic import command
from sqlalchemy import select, update

from app.storage.db import database_now, make_engine, make_session_factory
from app.storage.lease import Heartbeat, Holder, RigLeaseHeld, acquire, is_live, renew
from app.storage.migrate import alembic_config, upgrade
from app.storage.models import RigLease, Run
from app.storage.recorder import end_interrupted_runs
from tests.storage.postgres import postgres_url
from tests.waiting import wait_until


@pytest.fixture(params=["sqlite", "postgresql"])
def session_factory(request, tmp_path: Path):
    if request.param == "sqlite":
        url = f"sqlite:///{tmp_path / 'gyre.db'}"
    else:  # a database that outlives the test: emptied first
        url = postgres_url("gyre_store_test")
        command.downgrade(alembic_config(url), "base")
    upgrade(url)
    engine = make_engine(url)
    yield make_session_factory(engine)
    engine.dispose()


def lease_live(session_factory) -> bool:
    with session_factory() as session:
        lease = session.scalars(select(RigLease)).one()
        return is_live(lease, database_now(session))


def test_a_live_lease_is_refused_naming_its_holder(session_factory):
    first = Holder("first", "rig-pc", 4242)
    acquire(session_factory, "sim", first)
    with pytest.raises(RigLeaseHeld, match=r"rig-pc pid 4242, since 20"):
        acquire(session_factory, "sim", Holder("second", "other-pc", 7))
    acquire(session_factory, "lab2", Holder("second", "other-pc", 7))  # another rig is free


def test_an_expired_lease_is_taken_over_and_its_old_holder_cannot_renew(session_factory):
    crashed = Holder("crashed", "rig-pc", 1)
    acquire(session_factory, "sim", crashed)
    with session_factory.begin() as session:
        expired = database_now(session) - timedelta(seconds=1)
        session.execute(update(RigLease).values(expires_at=expired))
    acquire(session_factory, "sim", Holder("next", "rig-pc", 2))
    with session_factory.begin() as session:
        assert not renew(session, "sim", crashed)
        assert renew(session, "sim", Holder("next", "rig-pc", 2))


def test_the_heartbeat_keeps_the_lease_and_gives_it_back(session_factory):
    holder = Holder.this_process()
    acquire(session_factory, "sim", holder)
    with session_factory.begin() as session:  # as if its time had run out between two beats
        expired = database_now(session) - timedelta(seconds=1)
        session.execute(update(RigLease).values(expires_at=expired))
    assert not lease_live(session_factory)
    heartbeat = Heartbeat(session_factory, "sim", holder, interval_s=0.01)
    heartbeat.start()
    wait_until(lambda: lease_live(session_factory), what="the heartbeat to renew the lease")
    with pytest.raises(RigLeaseHeld):
        acquire(session_factory, "sim", Holder("other", "x", 3))
    heartbeat.stop()
    acquire(session_factory, "sim", Holder("other", "x", 3))


@pytest.mark.parametrize(("holder_skew_s", "other_skew_s"), [(0, 60), (0, -60), (60, 0), (-60, 0)])
def test_a_server_whose_clock_is_a_minute_off_cannot_take_a_live_lease(
    session_factory, holder_skew_s, other_skew_s
):
    """Lease times are the database's: a holder whose clock runs behind still holds, and a
    server whose clock runs ahead does not see the lease as expired (15 s < 60 s)."""
    holder = Holder("holder", "rig-pc", 1)
    with clock_off_by(holder_skew_s):
        acquire(session_factory, "sim", holder)
        with session_factory.begin() as session:
            assert renew(session, "sim", holder)
    with clock_off_by(other_skew_s), pytest.raises(RigLeaseHeld, match="rig-pc pid 1"):
        acquire(session_factory, "sim", Holder("other", "other-pc", 2))
    assert lease_live(session_factory)


def clock_off_by(seconds: float):
    """This process's clock (time.time, datetime.now) that many seconds off, and ticking; the
    database server's clock is untouched."""
    return time_machine.travel(datetime.now(UTC) + timedelta(seconds=seconds), tick=True)


def test_only_the_rigs_own_runs_left_running_are_closed(session_factory):
    with session_factory.begin() as session:
        for rig in ("sim", "lab2"):
            session.add(Run(rig=rig, kind="exploration", status="running", params={}))
    with session_factory.begin() as session:
        assert end_interrupted_runs(session, "sim") == 1
    with session_factory() as session:
        status = {run.rig: run.status for run in session.query(Run)}
    assert status == {"sim": "aborted", "lab2": "running"}


def test_a_lease_of_a_process_gone_on_this_host_is_taken_over_at_once(session_factory):
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    here = Holder.this_process()
    acquire(session_factory, "sim", Holder("killed", here.host, gone.pid))
    acquire(session_factory, "sim", here)  # no need to wait for the lease to expire
    with pytest.raises(RigLeaseHeld):  # but the lease of a live process (this one) holds
        acquire(session_factory, "sim", Holder("other", here.host, os.getppid()))
