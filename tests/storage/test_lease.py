"""A rig's lease: one live holder, taken over only once expired; stale runs closed per rig."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from datetime import timedelta
from pathlib import Path

import pytest
from sqlalchemy import update

from app.storage.db import make_engine, make_session_factory
from app.storage.lease import Heartbeat, Holder, RigLeaseHeld, acquire, renew
from app.storage.migrate import upgrade
from app.storage.models import RigLease, Run, utc_now
from app.storage.recorder import end_interrupted_runs


@pytest.fixture
def session_factory(tmp_path: Path):
    url = f"sqlite:///{tmp_path / 'gyre.db'}"
    upgrade(url)
    engine = make_engine(url)
    yield make_session_factory(engine)
    engine.dispose()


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
        session.execute(update(RigLease).values(expires_at=utc_now() - timedelta(seconds=1)))
    acquire(session_factory, "sim", Holder("next", "rig-pc", 2))
    with session_factory.begin() as session:
        assert not renew(session, "sim", crashed)
        assert renew(session, "sim", Holder("next", "rig-pc", 2))


def test_the_heartbeat_keeps_the_lease_and_gives_it_back(session_factory):
    holder = Holder.this_process()
    acquire(session_factory, "sim", holder, ttl_s=0.3)
    heartbeat = Heartbeat(session_factory, "sim", holder, interval_s=0.05, ttl_s=0.3)
    heartbeat.start()
    time.sleep(0.6)  # twice the lease's time: only the heartbeat keeps it live
    with pytest.raises(RigLeaseHeld):
        acquire(session_factory, "sim", Holder("other", "x", 3))
    heartbeat.stop()
    acquire(session_factory, "sim", Holder("other", "x", 3))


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
