"""The recorder on a real SQLite file: a locked database is retried, its bound and its
give-up time e-stop the rig ("cannot record: …"), and nothing queued is dropped."""

from __future__ import annotations

import sqlite3
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import func, select
from sqlalchemy.orm import sessionmaker

from app.control.programs import ScheduleProgram
from app.rig.simulate import sim_session
from app.storage import db
from app.storage.migrate import upgrade
from app.storage.models import Run, TransitionRow, utc_now
from app.storage.recorder import Recorder, RecorderLimits, RevolutionRecord, RunEnded
from tests.waiting import wait_until

pytestmark = pytest.mark.timeout(60)


@pytest.fixture
def database(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> Iterator[tuple[Path, sessionmaker]]:
    """A migrated SQLite file whose writers give up on a lock after 50 ms, and one run in it."""
    monkeypatch.setattr(db, "SQLITE_BUSY_TIMEOUT_MS", 50)
    path = tmp_path / "gyre.db"
    upgrade(f"sqlite:///{path}")
    engine = db.make_engine(f"sqlite:///{path}")
    factory = db.make_session_factory(engine)
    with factory.begin() as session:
        session.add(Run(id=1, kind="exploration", status="running", params={}))
    yield path, factory
    engine.dispose()


@pytest.fixture(scope="module")
def revolutions():
    session = sim_session(seed=0)
    return session.run(ScheduleProgram(["a1"] * 6, label="recorded"))


class WriteLock:
    """Another process's write transaction on the file, as a backup or a sqlite3 shell holds."""

    def __init__(self, path: Path) -> None:
        self.connection = sqlite3.connect(path, isolation_level=None, check_same_thread=False)
        self.connection.execute("BEGIN IMMEDIATE")

    def release(self) -> None:
        self.connection.execute("ROLLBACK")
        self.connection.close()


def transition_indices(factory: sessionmaker) -> list[int]:
    with factory() as session:
        return list(session.scalars(select(TransitionRow.index).order_by(TransitionRow.index)))


def faults_of(recorder_faults: list[str]):
    return lambda reason: recorder_faults.append(reason)


def test_a_lock_shorter_than_the_give_up_time_is_retried_and_nothing_is_lost(
    database, revolutions
) -> None:
    path, factory = database
    faults: list[str] = []
    recorder = Recorder(factory, faults_of(faults), RecorderLimits(give_up_s=30.0))
    recorder.start()
    lock = WriteLock(path)
    for event in revolutions:
        recorder.put(RevolutionRecord(1, event))
    recorder.put(RunEnded(1, "completed", None, utc_now()))
    time.sleep(0.5)  # several attempts fail with "database is locked" meanwhile
    assert transition_indices(factory) == []
    lock.release()
    recorder.close()
    assert recorder.failures >= 2 and faults == [] and recorder.fault is None
    assert transition_indices(factory) == list(range(len(revolutions)))
    with factory() as session:
        run = session.get(Run, 1)
        assert (run.status, run.revolutions_done) == ("completed", len(revolutions))


def test_writes_failing_past_the_give_up_time_report_cannot_record_then_land(
    database, revolutions
) -> None:
    path, factory = database
    faults: list[str] = []
    recorder = Recorder(factory, faults_of(faults), RecorderLimits(give_up_s=0.3))
    recorder.start()
    recorder.put(RevolutionRecord(1, revolutions[0]))
    wait_until(lambda: transition_indices(factory) == [0])
    lock = WriteLock(path)
    for event in revolutions[1:]:
        recorder.put(RevolutionRecord(1, event))
    recorder.put(RunEnded(1, "failed", "cannot record", utc_now()))
    wait_until(lambda: faults)
    assert len(faults) == 1 and faults[0].startswith("cannot record: database is locked")
    assert recorder.fault == faults[0]
    assert transition_indices(factory) == [0]  # what was committed before the fault is there
    lock.release()
    recorder.close()
    assert recorder.fault is None and len(faults) == 1
    assert transition_indices(factory) == list(range(len(revolutions)))
    with factory() as session:
        assert session.get(Run, 1).status == "failed"


def test_the_backlog_bound_reports_at_once_refuses_revolutions_and_keeps_run_ends(
    database, revolutions
) -> None:
    path, factory = database
    faults: list[str] = []
    recorder = Recorder(factory, faults_of(faults), RecorderLimits(max_backlog=3, give_up_s=30))
    lock = WriteLock(path)
    recorder.start()
    put_took_s = []
    for event in revolutions[:5]:
        started = time.perf_counter()
        recorder.put(RevolutionRecord(1, event))
        put_took_s.append(time.perf_counter() - started)
    recorder.put(RunEnded(1, "failed", "cannot record", utc_now()))
    assert max(put_took_s) < 0.05  # the loop's thread never waits on the database
    assert faults and all(f.startswith("cannot record: ") for f in faults)
    assert "bound 3" in faults[0]
    assert recorder.refused >= 1
    lock.release()
    recorder.close()
    written = transition_indices(factory)
    assert written == list(range(len(written))) and len(written) == 5 - recorder.refused
    with factory() as session:
        assert session.get(Run, 1).status == "failed"
        assert session.scalar(select(func.count()).select_from(TransitionRow)) == len(written)


def test_close_gives_up_on_a_database_that_stays_locked(database, revolutions) -> None:
    path, factory = database
    recorder = Recorder(factory, lambda reason: None, RecorderLimits(give_up_s=30))
    recorder.start()
    lock = WriteLock(path)
    recorder.put(RevolutionRecord(1, revolutions[0]))
    closer = threading.Thread(target=recorder.close, kwargs={"timeout_s": 0.3})
    closer.start()
    closer.join(timeout=5)
    assert not closer.is_alive()
    lock.release()
    assert transition_indices(factory) == []
