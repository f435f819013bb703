"""The recorder: one writer thread fed by a queue, one transaction per revolution."""

from __future__ import annotations

import logging
import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import insert, update
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import Session, sessionmaker

from app.control.events import RevolutionEvent
from app.storage.models import FrameRow, Run, TransitionRow, utc_now
from app.vision.features import FEATURE_NAMES, RevolutionFeatures

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RevolutionRecord:
    """A finished revolution of a run: its frames and its transition."""

    run_id: int
    event: RevolutionEvent

    def write(self, session: Session) -> None:
        event = self.event
        frames_per_revolution = len(event.frames)
        session.execute(
            insert(FrameRow),
            [
                {
                    "run_id": self.run_id,
                    "index": event.index * frames_per_revolution + frame.frame_in_revolution,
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
                }
                for frame in event.frames
            ],
        )
        session.add(
            TransitionRow(
                run_id=self.run_id,
                index=event.index,
                action=event.action,
                cost=event.cost,
                start_h_bar=_h_bar(event.start),
                h_bar=_h_bar(event.features),
                start_features=feature_list(event.start),
                features=feature_list(event.features),
                valid=event.valid,
            )
        )
        session.execute(
            update(Run).where(Run.id == self.run_id).values(revolutions_done=event.index + 1)
        )


@dataclass(frozen=True)
class RunEnded:
    """A run left the loop: its final status and why."""

    run_id: int
    status: str
    reason: str | None
    ended_at: datetime

    def write(self, session: Session) -> None:
        session.execute(
            update(Run)
            .where(Run.id == self.run_id)
            .values(status=self.status, reason=self.reason, ended_at=self.ended_at)
        )


@dataclass(frozen=True)
class SettleRecord:
    """The H̄ (None where invalid) of every revolution a run has held so far to come to rest."""

    run_id: int
    h_bars: tuple[float | None, ...]

    def write(self, session: Session) -> None:
        session.execute(
            update(Run).where(Run.id == self.run_id).values(settle_h_bars=list(self.h_bars))
        )


Record = RevolutionRecord | SettleRecord | RunEnded
OnFault = Callable[[str], None]
_STOP = object()


@dataclass(frozen=True)
class RecorderLimits:
    """How much the recorder may fall behind before the rig must stop moving.

    max_backlog: records waiting to be written; past it the recorder reports a fault, and
    revolutions that would exceed it are refused (run ends are always queued).
    give_up_s: how long one record may keep failing with a transient error (database locked,
    read-only, disk I/O) before the fault is reported; it is retried on after that, with
    exponential backoff from first_retry_s up to max_retry_s, until it is written.
    """

    max_backlog: int = 500
    give_up_s: float = 10.0
    first_retry_s: float = 0.05
    max_retry_s: float = 2.0


class Recorder:
    """Writes records in arrival order on its own thread; `put` never blocks the caller.

    A record is never dropped for a transient error: it is retried until written, so that
    every committed revolution is followed by the next one and a run's end always lands.
    `on_fault` hears "cannot record: ..." (from the caller of `put` or the writer thread) when
    the backlog reaches its bound or a write keeps failing; the rig service e-stops on it.
    """

    def __init__(
        self,
        session_factory: sessionmaker,
        on_fault: OnFault | None = None,
        limits: RecorderLimits | None = None,
    ) -> None:
        self._session_factory = session_factory
        self._on_fault = on_fault or (lambda reason: log.error("%s", reason))
        self.limits = limits or RecorderLimits()
        self._queue: queue.Queue = queue.Queue()
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)
        self._abandon = threading.Event()
        self.failures = 0
        self.refused = 0
        self.fault: str | None = None

    def start(self) -> None:
        self._thread.start()

    def put(self, record: Record) -> None:
        backlog = self._queue.qsize()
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
        return self._queue.qsize()

    def close(self, timeout_s: float = 10.0) -> None:
        """Write everything queued so far, then stop; after `timeout_s`, give up and log it."""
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
        if unwritten:
            log.error(
                "recorder stopped with %d records unwritten; runs left running are closed as "
                "aborted at the next start",
                unwritten,
            )

    def _write(self, record: Record) -> bool:
        """Write one record, retrying transient errors; False if it was given up."""
        delay_s = self.limits.first_retry_s
        failing_since: float | None = None
        while True:
            try:
                with self._session_factory.begin() as session:
                    record.write(session)
            except OperationalError as error:  # locked, read-only, disk I/O, connection lost
                self.failures += 1
                now = time.monotonic()
                failing_since = now if failing_since is None else failing_since
                if now - failing_since >= self.limits.give_up_s and self.fault is None:
                    log.error("recorder: %s", error)
                    self._report(f"{error.orig} (writes failing for {now - failing_since:.0f} s)")
                if self._abandon.wait(delay_s):
                    return False
                delay_s = min(2.0 * delay_s, self.limits.max_retry_s)
            except Exception as error:  # a record the database rejects: retrying cannot help
                self.failures += 1
                log.exception("recorder could not write %r", type(record).__name__)
                self._report(f"{type(record).__name__} rejected: {error}")
                return False
            else:
                if self._queue.qsize() < self.limits.max_backlog:
                    self.fault = None
                return True


def end_interrupted_runs(session: Session, rig: str) -> int:
    """Mark the rig's runs left 'running' by a previous process as aborted; return how many.

    Only the holder of the rig's lease may call this: the lease proves that no other server
    is still recording those runs.
    """
    result = session.execute(
        update(Run)
        .where(Run.rig == rig, Run.status == "running")
        .values(status="aborted", reason="server stopped during the run", ended_at=utc_now())
    )
    return result.rowcount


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
