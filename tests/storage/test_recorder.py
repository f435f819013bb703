"""The recorder on a real SQLite file: a locked database or a pool timeout is retried, its bound
and its give-up time e-stop the rig ("cannot record: …"), nothing queued is dropped, and a record
the database rejects is spilled to a file that `gyre import` loads again."""

from __future__ import annotations

import sqlite3
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
import sqlalchemy
from sqlalchemy import exc, func, select
from sqlalchemy.orm import sessionmaker
from typer.testing import CliRunner

from app.cli import cli
from app.control.programs import ScheduleProgram
from app.rig.simulate import sim_session
from app.storage import db
from app.storage.migrate import upgrade
from app.storage.models import FrameRow, Run, TransitionRow, utc_now
from app.storage.recorder import (
    Recorder,
    RecorderLimits,
    RevolutionRecord,
    RunEnded,
    import_spill,
)
from app.storage.spill import Spill, read_spill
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


def recorder_of(
    factory: sessionmaker, path: Path, faults: list[str], limits: RecorderLimits
) -> Recorder:
    """A recorder spilling beside the database file, reporting its faults into `faults`."""
    return Recorder(factory, faults_of(faults), limits, spill=Spill(spill_file(path)))


def spill_file(path: Path) -> Path:
    return path.with_name("gyre.db-sim.spill.jsonl")


def test_a_lock_shorter_than_the_give_up_time_is_retried_and_nothing_is_lost(
    database, revolutions
) -> None:
    path, factory = database
    faults: list[str] = []
    recorder = recorder_of(factory, path, faults, RecorderLimits(give_up_s=30.0))
    recorder.start()
    lock = WriteLock(path)
    for event in revolutions:
        recorder.put(RevolutionRecord(1, event))
    recorder.put(RunEnded(1, "completed", None, utc_now()))
    wait_until(lambda: recorder.failures >= 2, what="attempts failing on the lock")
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
    recorder = recorder_of(factory, path, faults, RecorderLimits(give_up_s=0.3))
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


def test_the_backlog_counts_the_record_being_written_so_at_zero_it_is_stored(database) -> None:
    """What a status poll or a test waits on: a run's end the writer holds, retrying a lock, is
    still backlog; once the backlog reads 0 the run reads ended."""
    path, factory = database
    faults: list[str] = []
    recorder = recorder_of(factory, path, faults, RecorderLimits(give_up_s=30.0))
    recorder.start()
    lock = WriteLock(path)
    recorder.put(RunEnded(1, "aborted", "stopped", utc_now()))
    wait_until(lambda: recorder.failures >= 1, what="the writer holding the run end on the lock")
    assert recorder.backlog == 1
    lock.release()
    wait_until(lambda: recorder.backlog == 0, what="the run end to land")
    with factory() as session:
        assert session.get(Run, 1).status == "aborted"
    recorder.close()
    assert faults == []


def test_the_backlog_bound_reports_at_once_refuses_revolutions_and_keeps_run_ends(
    database, revolutions
) -> None:
    path, factory = database
    faults: list[str] = []
    recorder = recorder_of(factory, path, faults, RecorderLimits(max_backlog=3, give_up_s=30))
    lock = WriteLock(path)
    recorder.start()
    for event in revolutions[:5]:
        recorder.put(RevolutionRecord(1, event))
    recorder.put(RunEnded(1, "failed", "cannot record", utc_now()))
    # Every put returned while the database is still locked: the loop never waits on it.
    assert transition_indices(factory) == [] and recorder.backlog >= 1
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


def test_close_gives_up_on_a_database_that_stays_locked_and_spills_the_rest(
    database, revolutions
) -> None:
    path, factory = database
    recorder = recorder_of(factory, path, [], RecorderLimits(give_up_s=30))
    recorder.start()
    lock = WriteLock(path)
    recorder.put(RevolutionRecord(1, revolutions[0]))
    recorder.put(RunEnded(1, "completed", None, utc_now()))
    closer = threading.Thread(target=recorder.close, kwargs={"timeout_s": 0.3})
    closer.start()
    closer.join(timeout=5)
    assert not closer.is_alive()
    lock.release()
    assert transition_indices(factory) == []
    # What was still queued is in the spill file, and loads from it.
    again = path.with_name("again" + spill_file(path).name)
    again.write_bytes(spill_file(path).read_bytes())
    with factory.begin() as session:
        assert import_spill(session, spill_file(path)) == (2, 0)
    with factory.begin() as session:  # the revolution is stored: only the run's end is rewritten
        assert import_spill(session, again) == (1, 1)
    assert transition_indices(factory) == [0]
    with factory() as session:
        assert session.get(Run, 1).status == "completed"


def test_a_pool_timeout_is_retried_and_the_record_lands(tmp_path: Path, revolutions) -> None:
    """The pool's TimeoutError is no rejection: the record waits for a connection."""
    path = tmp_path / "gyre.db"
    upgrade(f"sqlite:///{path}")
    engine = db.make_engine(f"sqlite:///{path}", pool_size=1, max_overflow=0, pool_timeout=0.05)
    factory = db.make_session_factory(engine)
    with factory.begin() as session:
        session.add(Run(id=1, kind="exploration", status="running", params={}))
    faults: list[str] = []
    recorder = recorder_of(factory, path, faults, RecorderLimits(give_up_s=30))
    held = engine.connect()  # the pool's only connection
    recorder.start()
    recorder.put(RevolutionRecord(1, revolutions[0]))
    wait_until(lambda: recorder.failures >= 2, what="attempts timing out on the pool")
    held.close()
    recorder.close()
    assert faults == [] and not spill_file(path).exists()
    assert transition_indices(factory) == [0]
    engine.dispose()


def test_a_record_the_database_rejects_is_spilled_named_and_imported_again(
    database, revolutions
) -> None:
    path, factory = database
    faults: list[str] = []
    recorder = recorder_of(factory, path, faults, RecorderLimits(give_up_s=30))
    recorder.start()
    recorder.put(RevolutionRecord(1, revolutions[0]))
    recorder.put(RevolutionRecord(2, revolutions[0]))  # run 2 does not exist: a foreign key
    recorder.put(RevolutionRecord(1, revolutions[1]))
    recorder.close()
    spill = spill_file(path)
    assert len(faults) == 1 and "FOREIGN KEY constraint failed" in faults[0]
    assert (
        faults[0].startswith("cannot record: RevolutionRecord rejected") and str(spill) in faults[0]
    )
    assert recorder.spill.holding == spill
    assert transition_indices(factory) == [0, 1]  # the others are written
    (kept,) = read_spill(spill, lambda record: record)
    assert (kept["type"], kept["run_id"], kept["index"]) == ("revolution", 2, 0)

    refused = CliRunner().invoke(cli, ["import", str(spill), "--db", f"sqlite:///{path}"])
    assert (
        refused.exit_code == 1 and "record 1 (RevolutionRows of run 2) rejected" in refused.output
    )
    with factory.begin() as session:  # the cause removed: the run it belongs to is there
        session.add(Run(id=2, kind="exploration", status="running", params={}))
    result = CliRunner().invoke(cli, ["import", str(spill), "--db", f"sqlite:///{path}"])
    assert result.exit_code == 0, result.output
    assert "imported 1 spilled records" in result.output and "0 were already" in result.output
    assert not spill.exists() and len(list(path.parent.glob(spill.name + ".imported-*"))) == 1
    with factory() as session:
        frames = session.scalar(select(func.count()).where(FrameRow.run_id == 2))
        run = session.get(Run, 2)
        transitions = session.scalars(select(TransitionRow).where(TransitionRow.run_id == 2))
        assert [t.index for t in transitions] == [0]
        assert frames == len(revolutions[0].frames) and run.revolutions_done == 1


def test_a_commit_that_went_through_before_its_connection_was_lost_is_not_written_twice(
    database, revolutions
) -> None:
    path, factory = database
    lost_once = []

    @sqlalchemy.event.listens_for(factory, "after_commit")
    def connection_lost_after_the_commit(_session) -> None:
        if not lost_once:
            lost_once.append(True)
            raise exc.OperationalError("COMMIT", {}, Exception("server closed the connection"))

    faults: list[str] = []
    recorder = recorder_of(factory, path, faults, RecorderLimits(give_up_s=30))
    recorder.start()
    recorder.put(RevolutionRecord(1, revolutions[0]))
    recorder.put(RevolutionRecord(1, revolutions[1]))
    recorder.close()
    assert lost_once and recorder.failures == 1
    assert faults == [] and not spill_file(path).exists()
    assert transition_indices(factory) == [0, 1]


def test_a_transient_error_class_is_retried_and_a_rejection_is_not() -> None:
    lost = exc.DBAPIError("SELECT 1", {}, Exception("server closed the connection"))
    lost.connection_invalidated = True
    for transient in (
        exc.TimeoutError("QueuePool limit of size 5 overflow 10 reached"),
        exc.OperationalError("INSERT", {}, Exception("database is locked")),
        exc.InterfaceError("INSERT", {}, Exception("connection already closed")),
        exc.DisconnectionError("gone"),
        lost,
    ):
        assert db.is_transient(transient), transient
    for rejected in (
        exc.IntegrityError("INSERT", {}, Exception("UNIQUE constraint failed")),
        exc.DataError("INSERT", {}, Exception("value too long")),
        TypeError("not a number"),
    ):
        assert not db.is_transient(rejected), rejected
