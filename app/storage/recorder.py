"""The recorder: one writer thread fed by a queue, one transaction per revolution."""

from __future__ import annotations

import logging
import math
import queue
import threading
from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import insert, update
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


Record = RevolutionRecord | RunEnded
_STOP = object()


class Recorder:
    """Writes records in arrival order on its own thread; `put` never blocks the caller."""

    def __init__(self, session_factory: sessionmaker) -> None:
        self._session_factory = session_factory
        self._queue: queue.Queue = queue.Queue()
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)
        self.failures = 0

    def start(self) -> None:
        self._thread.start()

    def put(self, record: Record) -> None:
        self._queue.put_nowait(record)

    @property
    def backlog(self) -> int:
        return self._queue.qsize()

    def close(self) -> None:
        """Write everything queued so far, then stop the thread."""
        self._queue.put(_STOP)
        self._thread.join()

    def _run(self) -> None:
        while (record := self._queue.get()) is not _STOP:
            try:
                with self._session_factory.begin() as session:
                    record.write(session)
            except Exception:
                self.failures += 1
                log.exception("recorder could not write %r", type(record).__name__)


def end_interrupted_runs(session: Session) -> int:
    """Mark runs left 'running' by a previous process as aborted; return how many."""
    result = session.execute(
        update(Run)
        .where(Run.status == "running")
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
