"""The video encoder: one thread fed by a bounded queue, one video file per run.

The loop's listener hands it a revolution's images and returns at once: when the images waiting
would pass the queue's bound (`max_backlog_bytes`), the revolution is dropped from the video and
counted, never waited for, so that no tick is delayed by encoding. Encoding runs on its own
thread at a lower priority (Linux nice +10 for that thread), with one x264 thread; a loop on
SCHED_FIFO preempts it anyway. A video that fails to be written (disk full, say) ends `failed`
with the reason; the rig goes on, since its rows are what every fit needs.
"""

from __future__ import annotations

import contextlib
import logging
import os
import queue
import threading
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy import update
from sqlalchemy.orm import Session

from app.storage.models import VideoRow
from app.storage.video import VideoError, VideoWriter, video_path

log = logging.getLogger(__name__)
ENCODER_NICE = 10
REASON_LENGTH = VideoRow.__table__.c.reason.type.length
Images = Sequence[tuple[int, np.ndarray]]  # (pts in loop periods, BGR image)


@dataclass(frozen=True)
class VideoEnded:
    """A run's video is closed: what it holds. A record for the recorder, which writes it in
    order after the run's revolutions."""

    run_id: int
    status: str  # complete, empty (no frame reached it) or failed
    lead_in_frames: int
    frames: int
    dropped_frames: int
    width_px: int | None
    height_px: int | None
    bytes: int
    reason: str | None = None

    def write(self, session: Session) -> None:
        reason = None if self.reason is None else self.reason[:REASON_LENGTH]
        values = asdict(self) | {"reason": reason}
        del values["run_id"]
        session.execute(update(VideoRow).where(VideoRow.run_id == self.run_id).values(**values))

    def landed(self, _session: Session) -> bool:
        return False  # writing it again is harmless

    def to_json(self) -> dict[str, Any]:
        return {"type": "video_ended", **asdict(self)}


@dataclass(frozen=True)
class _Open:
    run_id: int
    name: str
    frame_period_s: float


@dataclass(frozen=True)
class _Frames:
    run_id: int
    images: Images
    bytes: int


@dataclass(frozen=True)
class _Dropped:
    run_id: int
    frames: int


@dataclass(frozen=True)
class _End:
    run_id: int
    lead_in_frames: int


_STOP = object()


class _RunVideo:
    """One run's file as the encoder thread keeps it: opened at its first frame."""

    def __init__(self, root: Path, item: _Open) -> None:
        self.root, self.name, self.frame_period_s = root, item.name, item.frame_period_s
        self.writer: VideoWriter | None = None
        self.dropped = 0
        self.reason: str | None = None

    def write(self, images: Images) -> bool:
        """Encode the images; False if the video failed here (it takes no frame after that)."""
        if self.reason is not None:
            self.dropped += len(images)
            return True
        try:
            if self.writer is None:
                self.writer = VideoWriter(video_path(self.root, self.name), self.frame_period_s)
            for pts, image in images:
                self.writer.write(image, pts)
        except VideoError as error:
            log.exception("video %s failed", self.name)
            self.reason = f"{type(error).__name__}: {error}"
            self.dropped += len(images)
            if self.writer is not None:
                self.writer.abandon()
            return False
        return True

    def end(self, item: _End) -> VideoEnded:
        run_id, lead_in = item.run_id, item.lead_in_frames
        frames = 0 if self.writer is None else self.writer.frames
        if self.reason is not None:
            return VideoEnded(
                run_id, "failed", lead_in, frames, self.dropped, None, None, 0, self.reason
            )
        if self.writer is None:
            return VideoEnded(run_id, "empty", lead_in, 0, self.dropped, None, None, 0)
        try:
            stats = self.writer.close()
        except VideoError as error:
            log.exception("video %s could not be finished", self.name)
            reason = f"{type(error).__name__}: {error}"
            return VideoEnded(
                run_id, "failed", lead_in, frames, self.dropped, None, None, 0, reason
            )
        return VideoEnded(
            run_id,
            "complete",
            lead_in,
            stats.frames,
            self.dropped,
            stats.width_px,
            stats.height_px,
            stats.bytes,
        )


class VideoRecorder:
    """Encodes runs' frames on its own thread; `open`, `put` and `end` never block.

    `on_ended` hears each run's `VideoEnded` (on the encoder thread) once its file is closed.
    """

    def __init__(
        self,
        root: Path,
        on_ended: Callable[[VideoEnded], None],
        max_backlog_bytes: int,
    ) -> None:
        self.root = root
        self._on_ended = on_ended
        self.max_backlog_bytes = max_backlog_bytes
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._backlog_bytes = 0
        self._backlog_frames = 0
        self.dropped_frames = 0  # over the server's life, every run's
        self.failures = 0
        self._thread = threading.Thread(target=self._run, name="video-encoder", daemon=True)

    @property
    def backlog_frames(self) -> int:
        return self._backlog_frames

    def start(self) -> None:
        self._thread.start()

    def open(self, run_id: int, name: str, frame_period_s: float) -> None:
        """Begin the run's video, the file `name` in the video directory (made at its first
        frame, never over another file)."""
        self._queue.put(_Open(run_id, name, frame_period_s))

    def put(self, run_id: int, images: Images) -> bool:
        """Queue a revolution's images for the run's video; False if they were dropped because
        the encoder is that far behind (counted in `dropped_frames`)."""
        size = sum(image.nbytes for _, image in images)
        with self._lock:
            if self._backlog_bytes + size > self.max_backlog_bytes:
                self.dropped_frames += len(images)
                dropped = True
            else:
                self._backlog_bytes += size
                self._backlog_frames += len(images)
                dropped = False
        self._queue.put(_Dropped(run_id, len(images)) if dropped else _Frames(run_id, images, size))
        return not dropped

    def end(self, run_id: int, lead_in_frames: int) -> None:
        """Close the run's video once what was queued for it is written; `lead_in_frames`: how
        many of its frames come before its first row."""
        self._queue.put(_End(run_id, lead_in_frames))

    def close(self, timeout_s: float = 30.0) -> None:
        """Write what is queued, close every video, stop."""
        self._queue.put(_STOP)
        if self._thread.is_alive():
            self._thread.join(timeout_s)

    def _run(self) -> None:
        # Linux sets a thread's own nice; elsewhere the thread keeps the process's priority.
        with contextlib.suppress(AttributeError, OSError):
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), ENCODER_NICE)
        videos: dict[int, _RunVideo] = {}
        while (item := self._queue.get()) is not _STOP:
            if isinstance(item, _Open):
                videos[item.run_id] = _RunVideo(self.root, item)
            elif isinstance(item, _Frames):
                video = videos.get(item.run_id)
                if video is not None and not video.write(item.images):
                    self.failures += 1
                with self._lock:
                    self._backlog_bytes -= item.bytes
                    self._backlog_frames -= len(item.images)
            elif isinstance(item, _Dropped):
                if (video := videos.get(item.run_id)) is not None:
                    video.dropped += item.frames
            elif (video := videos.pop(item.run_id, None)) is not None:
                self._on_ended(video.end(item))
        for run_id, video in videos.items():  # a run the service never ended: keep the file
            self._on_ended(video.end(_End(run_id, 0)))
