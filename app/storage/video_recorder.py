"""The server's side of the video: a bounded queue of runs' frames, fed by the loop's
listener, and a sender thread that hands them to the encoder process (`video_encoder`).

The listener's calls return at once: when the images waiting would pass the queue's bound
(`max_backlog_bytes`), the revolution is dropped from the video and counted, never waited for,
so that no tick is delayed by encoding. A video that fails to be written (disk full, say) ends
`failed` with the reason; so does every video the encoder held if its process dies, and the
next run's video starts a new one. The rig goes on either way: its rows are what every fit
needs. As shipped the encoder runs only on CPU time nothing else wants (`Scheduling`), so on a
machine kept busy it may not finish: the server's stop waits a bounded time, then ends what it
still holds failed.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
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
from app.storage.video_encoder import (
    DEFAULT_PRESET,
    Dropped,
    Encoded,
    End,
    Frames,
    Open,
    Preset,
    Scheduling,
    encode,
)

log = logging.getLogger(__name__)
REASON_LENGTH = VideoRow.__table__.c.reason.type.length
Images = Sequence[tuple[int, np.ndarray]]  # (pts in loop periods, BGR image)
CLOSE_TIMEOUT_S = 30.0
# A fork server started clean, with the codec loaded once: each encoder process after the first
# starts in milliseconds, and none inherits the server's threads (forking them is unsafe).
_START_METHOD = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
_CONTEXT = multiprocessing.get_context(_START_METHOD)
if _START_METHOD == "forkserver":
    _CONTEXT.set_forkserver_preload(["app.storage.video"])


@dataclass(frozen=True)
class VideoEnded(Encoded):
    """A run's video is closed: what it holds. A record for the recorder, which writes it in
    order after the run's revolutions."""

    def write(self, session: Session) -> bool:
        """Whether the run's video row is stored."""
        reason = None if self.reason is None else self.reason[:REASON_LENGTH]
        values = asdict(self) | {"reason": reason}
        del values["run_id"]
        ended = session.execute(
            update(VideoRow).where(VideoRow.run_id == self.run_id).values(**values)
        )
        return bool(ended.rowcount)

    def landed(self, _session: Session) -> bool:
        return False  # writing it again is harmless

    def to_json(self) -> dict[str, Any]:
        return {"type": "video_ended", **asdict(self)}


class _Encoder:
    """One encoder process and the thread that hears its closed videos."""

    def __init__(
        self,
        root: Path,
        scheduling: Scheduling,
        preset: Preset,
        on_encoded: Callable[[Encoded], None],
        on_exit: Callable[[str], None],
    ) -> None:
        their_inbox, self._inbox = _CONTEXT.Pipe(duplex=False)
        self._outbox, their_outbox = _CONTEXT.Pipe(duplex=False)
        self.process = _CONTEXT.Process(
            target=encode,
            args=(root, their_inbox, their_outbox, scheduling, preset),
            name="gyre-video-encoder",
            daemon=True,
        )
        self.process.start()
        # The process holds these ends now; while this one did too, the pipes of a process
        # that died would never end.
        their_inbox.close()
        their_outbox.close()
        self._on_encoded, self._on_exit = on_encoded, on_exit
        self._kill_reason: str | None = None
        self._listener = threading.Thread(target=self._listen, name="video-ended", daemon=True)
        self._listener.start()

    @property
    def running(self) -> bool:
        return self._listener.is_alive()

    def send(self, item: Open | Frames | Dropped | End, images: Images = ()) -> None:
        """OSError if the process is gone. A revolution's images go as one message: each write
        lets go of the interpreter lock and takes it back, and every take can make the loop's
        thread wait for it."""
        self._inbox.send(item)
        if images:
            self._inbox.send_bytes(b"".join(memoryview(image).cast("B") for _, image in images))

    def stop(self) -> None:
        """Let it close its videos and end."""
        with contextlib.suppress(OSError):
            self._inbox.send(None)
        self._inbox.close()
        self._listener.join()
        self.process.join()

    def kill(self, reason: str) -> None:
        """End it now; the videos it held end failed with `reason`."""
        self._kill_reason = reason
        self.process.kill()

    def wait_ended(self) -> None:
        self._listener.join()

    def _listen(self) -> None:
        with contextlib.suppress(EOFError, OSError):  # the process has ended
            while True:
                self._on_encoded(self._outbox.recv())
        self.process.join()
        self._outbox.close()
        exit_code = self.process.exitcode
        self._on_exit(
            self._kill_reason or f"the video encoder process ended (exit code {exit_code})"
        )


_STOP = object()


class VideoRecorder:
    """Hands runs' frames to an encoder process; `open`, `put` and `end` never block.

    `on_ended` hears each run's `VideoEnded` once its file is closed (on a thread of this
    recorder's); `scheduling`: how the encoder shares a busy machine, `preset`: x264's speed
    against bytes (`video_encoder`).
    """

    def __init__(
        self,
        root: Path,
        on_ended: Callable[[VideoEnded], None],
        max_backlog_bytes: int,
        scheduling: Scheduling = "idle",
        preset: Preset = DEFAULT_PRESET,
    ) -> None:
        self.root = root
        self.scheduling, self.preset = scheduling, preset
        self._on_ended = on_ended
        self.max_backlog_bytes = max_backlog_bytes
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._backlog_bytes = 0
        self._backlog_frames = 0
        self.dropped_frames = 0  # over the server's life, every run's
        self.failures = 0  # videos ended failed
        self._encoding: set[int] = set()  # runs opened in the encoder and not yet ended
        self._encoder: _Encoder | None = None
        self._sender = threading.Thread(target=self._send, name="video-sender", daemon=True)
        self._given_up: str | None = None  # why close stopped waiting for the encoder

    @property
    def backlog_frames(self) -> int:
        return self._backlog_frames

    @property
    def encoder_pid(self) -> int | None:
        """The encoder process's pid while one runs (one starts with a run's video)."""
        encoder = self._encoder
        return encoder.process.pid if encoder is not None and encoder.running else None

    def start(self) -> None:
        self._sender.start()

    def open(self, run_id: int, name: str, frame_period_s: float) -> None:
        """Begin the run's video, the file `name` in the video directory (made at its first
        frame, never over another file)."""
        self._queue.put(Open(run_id, name, frame_period_s))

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
        self._queue.put(Dropped(run_id, len(images)) if dropped else (run_id, images, size))
        return not dropped

    def end(self, run_id: int, lead_in_frames: int) -> None:
        """Close the run's video once what was queued for it is written; `lead_in_frames`: how
        many of its frames come before its first row."""
        self._queue.put(End(run_id, lead_in_frames))

    def close(self, timeout_s: float = CLOSE_TIMEOUT_S) -> None:
        """Write what is queued, close every video, stop. An encoder still at work after
        `timeout_s` (on a machine too busy to give it time) is killed: the videos it held, and
        those still to start, end failed saying so."""
        self._queue.put(_STOP)
        self._sender.join(timeout_s if self._sender.is_alive() else 0)
        if not self._sender.is_alive():
            return
        self._given_up = f"the video encoder had not finished {timeout_s:g} s after the stop"
        log.error("%s: killed", self._given_up)
        while self._sender.is_alive():  # it may be starting one for a queued run
            if (encoder := self._encoder) is not None:
                encoder.kill(self._given_up)
            self._sender.join(0.1)

    def _send(self) -> None:
        while (item := self._queue.get()) is not _STOP:
            if isinstance(item, tuple):
                run_id, images, size = item
                pts = tuple(pts for pts, _ in images)
                shapes = tuple(image.shape for _, image in images)
                self._deliver(Frames(run_id, pts, shapes), images)
                with self._lock:
                    self._backlog_bytes -= size
                    self._backlog_frames -= len(images)
            else:
                self._deliver(item)
        if self._encoder is not None:
            self._encoder.stop()

    def _deliver(self, item: Open | Frames | Dropped | End, images: Images = ()) -> None:
        """Send to the encoder, starting one for a run's first message if none runs; a message
        for a run whose encoder died is dropped (that video has ended failed)."""
        if self._given_up is not None:
            if isinstance(item, Open):
                self._ended(Encoded.failed(item.run_id, self._given_up))
            return
        with self._lock:
            if isinstance(item, Open):
                self._encoding.add(item.run_id)
            elif item.run_id not in self._encoding:
                return
        if self._encoder is None or not self._encoder.running:
            self._encoder = _Encoder(
                self.root, self.scheduling, self.preset, self._ended, self._encoder_exited
            )
        try:
            self._encoder.send(item, images)
        except OSError:
            self._encoder.wait_ended()  # it has ended the runs it held, this one's too

    def _ended(self, encoded: Encoded) -> None:
        with self._lock:
            self._encoding.discard(encoded.run_id)
            if encoded.status == "failed":
                self.failures += 1
        self._on_ended(VideoEnded(**asdict(encoded)))

    def _encoder_exited(self, reason: str) -> None:
        """The process is gone: every video it held ends failed, with `reason`."""
        with self._lock:
            orphans, self._encoding = sorted(self._encoding), set()
            self.failures += len(orphans)
        for run_id in orphans:
            log.error("video of run %d: %s", run_id, reason)
            self._on_ended(VideoEnded(**asdict(Encoded.failed(run_id, reason))))
