"""The recorder: one writer thread fed by a queue, one transaction per revolution."""

from __future__ import annotations

import logging
import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from datetime import datetime
from pathlib import Path
from typing import Any

from sqlalchemy import case, exists, insert, select, update
from sqlalchemy.orm import Session, sessionmaker

from app.control.events import RevolutionEvent
from app.storage import transition_blocks
from app.storage.db import REJECTED, cause, is_transient
from app.storage.models import FrameRow, Run, TransitionRow, VideoRow, utc_now
from app.storage.spill import Spill, SpillError, read_spill
from app.storage.video_files import BEING_WRITTEN
from app.storage.video_recorder import VideoEnded
from app.vision.features import FEATURE_NAMES, RevolutionFeatures

log = logging.getLogger(__name__)
REASON_LENGTH = Run.__table__.c.reason.type.length


@dataclass(frozen=True)
class RevolutionRows:
    """A revolution as the rows it adds to its run: what is written, and what a spill keeps."""

    run_id: int
    index: int
    frames: tuple[dict[str, Any], ...]
    transition: dict[str, Any]

    def write(self, session: Session) -> bool:
        """Whether the run is stored (else its rows are rejected: a foreign key)."""
        session.execute(insert(FrameRow), [{"run_id": self.run_id, **f} for f in self.frames])
        session.execute(
            insert(TransitionRow).values(run_id=self.run_id, index=self.index, **self.transition)
        )
        transition_blocks.after_insert(session, self.run_id, self.index)
        done = self.index + 1  # never lowered: a re-imported revolution may be an earlier one
        counted = session.execute(
            update(Run)
            .where(Run.id == self.run_id)
            .values(
                revolutions_done=case(
                    (Run.revolutions_done < done, done), else_=Run.revolutions_done
                )
            )
        )
        return bool(counted.rowcount)

    def landed(self, session: Session) -> bool:
        """Already committed: an attempt whose commit went through before its connection was
        lost, so the retry must not insert it twice."""
        return bool(
            session.scalar(
                select(
                    exists().where(
                        TransitionRow.run_id == self.run_id, TransitionRow.index == self.index
                    )
                )
            )
        )

    def to_json(self) -> dict[str, Any]:
        return {"type": "revolution", **asdict(self)}


@dataclass(frozen=True)
class RevolutionRecord:
    """A finished revolution of a run: its frames and its transition. `video_lead_in`: the
    frames of the run's video before its first row (a frame's pts is that plus its index), or
    None when this revolution is not in the video."""

    run_id: int
    event: RevolutionEvent
    video_lead_in: int | None = None

    @classmethod
    def of(
        cls, run_id: int, event: RevolutionEvent, video_lead_in: int | None = None
    ) -> RevolutionRecord:
        """The record without the revolution's images, which a backlog must not hold on to."""
        return cls(run_id, replace(event, images=()), video_lead_in)

    def rows(self) -> RevolutionRows:
        event = self.event
        frames_per_revolution = len(event.frames)
        first = event.index * frames_per_revolution
        lead_in = self.video_lead_in
        frames = tuple(
            {
                "index": first + frame.frame_in_revolution,
                "revolution": event.index,
                "t": frame.t_s,
                "h": frame.detection.h_px,
                "ball_x": _x(frame.detection.ball_px),
                "ball_y": _y(frame.detection.ball_px),
                "patch_x": _x(frame.detection.patch_px),
                "patch_y": _y(frame.detection.patch_px),
                "ok": frame.detection.ok,
                "target_1": frame.targets[0],
                "target_2": frame.targets[1],
                "video_pts": None
                if lead_in is None
                else lead_in + first + frame.frame_in_revolution,
            }
            for frame in event.frames
        )
        transition = {
            "action": event.action,
            "cost": event.cost,
            "start_h_bar": _h_bar(event.start),
            "h_bar": _h_bar(event.features),
            "start_features": feature_list(event.start),
            "features": feature_list(event.features),
            "valid": event.valid,
        }
        return RevolutionRows(self.run_id, event.index, frames, transition)

    def write(self, session: Session) -> bool:
        return self.rows().write(session)

    def landed(self, session: Session) -> bool:
        return self.rows().landed(session)

    def to_json(self) -> dict[str, Any]:
        return self.rows().to_json()


@dataclass(frozen=True)
class RunEnded:
    """A run left the loop: its final status and why."""

    run_id: int
    status: str
    reason: str | None
    ended_at: datetime

    def write(self, session: Session) -> bool:
        """Whether the run is stored (else nothing is written)."""
        reason = None if self.reason is None else self.reason[:REASON_LENGTH]  # never rejected
        ended = session.execute(
            update(Run)
            .where(Run.id == self.run_id)
            .values(status=self.status, reason=reason, ended_at=self.ended_at)
        )
        if not ended.rowcount:
            return False
        transition_blocks.seal_tail(session, self.run_id)
        return True

    def landed(self, _session: Session) -> bool:
        return False  # writing it again is harmless

    def to_json(self) -> dict[str, Any]:
        return {"type": "run_ended", **asdict(self), "ended_at": self.ended_at.isoformat()}


@dataclass(frozen=True)
class SettleRecord:
    """The H̄ (None where invalid) of every revolution a run has held so far to come to rest."""

    run_id: int
    h_bars: tuple[float | None, ...]

    def write(self, session: Session) -> bool:
        """Whether the run is stored."""
        settled = session.execute(
            update(Run).where(Run.id == self.run_id).values(settle_h_bars=list(self.h_bars))
        )
        return bool(settled.rowcount)

    def landed(self, _session: Session) -> bool:
        return False  # writing it again is harmless

    def to_json(self) -> dict[str, Any]:
        return {"type": "settle", "run_id": self.run_id, "h_bars": list(self.h_bars)}


Record = RevolutionRecord | RevolutionRows | SettleRecord | RunEnded | VideoEnded


def record_from_json(data: dict[str, Any]) -> Record:
    """The record a spill file's line holds (its `to_json`); KeyError/TypeError/ValueError if
    the line is not one."""
    kind = data["type"]
    fields = {key: value for key, value in data.items() if key != "type"}
    if kind == "revolution":
        return RevolutionRows(
            fields["run_id"], fields["index"], tuple(fields["frames"]), fields["transition"]
        )
    if kind == "settle":
        return SettleRecord(fields["run_id"], tuple(fields["h_bars"]))
    if kind == "run_ended":
        return RunEnded(**(fields | {"ended_at": datetime.fromisoformat(fields["ended_at"])}))
    if kind == "video_ended":
        return VideoEnded(**fields)
    raise ValueError(f"unknown record type {kind!r}")


OnFault = Callable[[str], None]
_STOP = object()


@dataclass(frozen=True)
class RecorderLimits:
    """How much the recorder may fall behind before the rig must stop moving.

    max_backlog: records waiting to be written; past it the recorder reports a fault, and
    revolutions that would exceed it are refused (run ends are always queued).
    give_up_s: how long one record may keep failing with a transient error (pool timeout,
    database locked, connection lost, server restarting, read-only, disk I/O) before the fault
    is reported; it is retried on after that, with exponential backoff from first_retry_s up to
    max_retry_s, until it is written.
    """

    max_backlog: int = 500
    give_up_s: float = 10.0
    first_retry_s: float = 0.05
    max_retry_s: float = 2.0


class Recorder:
    """Writes records in arrival order on its own thread; `put` never blocks the caller.

    A record is never dropped, but for one that finds its run no longer stored (a video that
    ended after its run was deleted: logged). A transient error is retried until the record is
    written, so that every committed revolution is followed by the next one and a run's end
    always lands.
    A record the database rejects (an integrity or data error), and whatever is still queued
    when `close` gives up, goes to the spill file, from which `gyre import` loads it again.
    `on_fault` hears "cannot record: ..." (from the caller of `put` or the writer thread) when
    the backlog reaches its bound, a write keeps failing, or a record was spilled; the rig
    service e-stops on it.
    """

    def __init__(
        self,
        session_factory: sessionmaker,
        on_fault: OnFault | None = None,
        limits: RecorderLimits | None = None,
        *,
        spill: Spill,
    ) -> None:
        self._session_factory = session_factory
        self._on_fault = on_fault or (lambda reason: log.error("%s", reason))
        self.limits = limits or RecorderLimits()
        self.spill = spill
        self._queue: queue.Queue = queue.Queue()
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)
        self._abandon = threading.Event()
        self.failures = 0
        self.refused = 0
        self.fault: str | None = None

    def start(self) -> None:
        self._thread.start()

    def put(self, record: Record) -> None:
        backlog = self.backlog
        if isinstance(record, RevolutionRecord) and backlog >= self.limits.max_backlog:
            self.refused += 1
            log.error(
                "recorder: revolution %d of run %d refused", record.event.index, record.run_id
            )
            self._report(
                f"{backlog} records waiting to be written (bound {self.limits.max_backlog})"
            )
            return
        self._queue.put_nowait(record)
        if backlog + 1 >= self.limits.max_backlog:
            self._report(
                f"{backlog + 1} records waiting to be written (bound {self.limits.max_backlog})"
            )

    @property
    def backlog(self) -> int:
        """Records put and not yet written (or spilled), the one in the writer's hands included:
        at 0, every record put so far is in the database or the spill file (the queue's own
        count of items not yet marked done, so the writer marks each after writing it)."""
        return self._queue.unfinished_tasks

    def close(self, timeout_s: float = 10.0) -> None:
        """Write everything queued so far, then stop; after `timeout_s`, spill what is left."""
        self._queue.put(_STOP)
        self._thread.join(timeout_s)
        if self._thread.is_alive():
            self._abandon.set()
            self._thread.join()

    def _report(self, problem: str) -> None:
        self.fault = f"cannot record: {problem}"
        self._on_fault(self.fault)

    def _run(self) -> None:
        unwritten = 0
        while (record := self._queue.get()) is not _STOP:
            if self._abandon.is_set() or not self._write(record):
                unwritten += 1
                self._keep(record, "the server stopped before the database took it")
            self._queue.task_done()
        self._queue.task_done()  # the stop sentinel's
        if unwritten:
            log.error(
                "recorder stopped with %d records unwritten, kept in %s (`gyre import` loads "
                "them); runs left running are closed as aborted at the next start",
                unwritten,
                self.spill.path,
            )

    def _write(self, record: Record) -> bool:
        """Write one record, retrying transient errors, or spill it if the database rejects
        it; False if it was given up (the recorder is closing)."""
        delay_s = self.limits.first_retry_s
        failing_since: float | None = None
        while True:
            try:
                with self._session_factory.begin() as session:
                    again = failing_since is not None and record.landed(session)
                    if not again and not record.write(session):
                        log.warning(
                            "%s of run %d not recorded: the run is no longer stored",
                            type(record).__name__,
                            record.run_id,
                        )
            except Exception as error:
                self.failures += 1
                if not is_transient(error):  # retrying cannot help
                    log.exception("the database rejected %s", type(record).__name__)
                    self._keep(record, cause(error))
                    self._report(
                        f"{type(record).__name__} rejected: {cause(error)}; kept in "
                        f"{self.spill.path}"
                    )
                    return True
                now = time.monotonic()
                failing_since = now if failing_since is None else failing_since
                if now - failing_since >= self.limits.give_up_s and self.fault is None:
                    log.error("recorder: %s", error)
                    failing_s = now - failing_since
                    self._report(f"{cause(error)} (writes failing for {failing_s:.0f} s)")
                if self._abandon.wait(delay_s):
                    return False
                delay_s = min(2.0 * delay_s, self.limits.max_retry_s)
            else:
                if self.backlog <= self.limits.max_backlog:
                    self.fault = None
                return True

    def _keep(self, record: Record, why: str) -> None:
        try:
            self.spill.keep(record.to_json(), why)
        except (OSError, TypeError, ValueError):  # the last resort: the record, in the log
            log.exception("could not spill %r: %s", why, record.to_json())


def import_spill(session: Session, path: Path) -> tuple[int, int]:
    """Write a spill file's records, in order, in the caller's transaction: (written, already
    there). A revolution already stored (its commit went through although its connection was
    lost) is skipped. SpillError if a line is not a record, the database rejects one, or its run
    (or the run's video) is not stored here (naming it): then nothing is written."""
    records = read_spill(path, record_from_json)
    there = 0
    written_blocks: set[tuple[int, int]] = set()
    for number, record in enumerate(records, start=1):
        if record.landed(session):
            there += 1
            continue
        what = f"{path}: record {number} ({type(record).__name__} of run {record.run_id})"
        try:
            stored = record.write(session)
        except REJECTED as error:
            raise SpillError(f"{what} rejected: {cause(error)}") from None
        if not stored:
            missing = "its video" if isinstance(record, VideoEnded) else f"run {record.run_id}"
            raise SpillError(
                f"{what}: {missing} is not in this database; is it the one the server "
                "spilled from (--db)?"
            )
        if isinstance(record, RevolutionRows):
            written_blocks.add((record.run_id, transition_blocks.first_of(record.index)))
    for run_id, first in sorted(written_blocks):  # a revolution may land in a sealed block
        transition_blocks.seal(
            session, run_id, first, first + transition_blocks.BLOCK_TRANSITIONS - 1
        )
    return len(records) - there, there


def end_interrupted_runs(session: Session, rig: str) -> int:
    """Mark the rig's runs left 'running' by a previous process as aborted, seal the blocks of
    their last transitions (app.storage.transition_blocks) and mark its videos left being written
    as interrupted (a fragmented MP4 is readable up to its last fragment); return how many runs.

    Only the holder of the rig's lease may call this: the lease proves that no other server
    is still recording those runs.
    """
    interrupted = session.scalars(
        select(Run.id).where(Run.rig == rig, Run.status == "running").order_by(Run.id)
    ).all()
    for run_id in interrupted:
        session.execute(
            update(Run)
            .where(Run.id == run_id)
            .values(status="aborted", reason="server stopped during the run", ended_at=utc_now())
        )
        transition_blocks.seal_tail(session, run_id)
    session.execute(
        update(VideoRow)
        .where(
            VideoRow.status == BEING_WRITTEN,
            VideoRow.run_id.in_(select(Run.id).where(Run.rig == rig)),
        )
        .values(status="interrupted", reason="the server stopped while writing it")
    )
    return len(interrupted)


def feature_list(features: RevolutionFeatures) -> list[float | None]:
    """The feature vector as JSON-safe numbers (None for NaN)."""
    return [_finite(value) for value in features.vector(FEATURE_NAMES)]


def _h_bar(features: RevolutionFeatures) -> float | None:
    return features.h_bar if features.valid else None


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _x(point: tuple[float, float] | None) -> float | None:
    return None if point is None else point[0]


def _y(point: tuple[float, float] | None) -> float | None:
    return None if point is None else point[1]
