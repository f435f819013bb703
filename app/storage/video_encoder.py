"""The video encoder process: it reads runs' frames from a pipe and writes each run's video file.

A process, not a thread of the server, so that x264 and the frames' conversion never hold the
interpreter lock the control loop waits for: on a thread, at 20× real time (about 220 frames a
second to encode), it moved the loop's tick error p99 from 2.05 to 3.10 ms
(`benchmarks/service_timing.py --video both --sim-speed 20`).

The pipe carries, in order: `Open`, `Frames` (each followed by its images' raw bytes),
`Dropped`, `End`, and None to stop. Back comes an `Encoded` for each run once its file is closed.
The server's module (`video_recorder`) imports this one for these messages; only the process's
entry, `encode`, loads PyAV.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import signal
from collections.abc import Iterable
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

from app.storage.video_layout import video_path

if TYPE_CHECKING:
    from app.storage.video import VideoWriter

log = logging.getLogger(__name__)
# How the encoder shares a busy machine (Settings.video_encoder): "idle", only on CPU time no
# other task wants (Linux's SCHED_IDLE; elsewhere the niceness below), or "nice", at that niceness.
Scheduling = Literal["idle", "nice"]
ENCODER_NICE = 10
# x264's trade of CPU time per frame for bytes (Settings.video_preset), fastest first; on the
# simulated camera (benchmarks/video_codecs.py) ultrafast costs less than half of veryfast's time
# for over twice its bytes, and the vision sees the same in each.
Preset = Literal["ultrafast", "superfast", "veryfast", "faster", "fast", "medium"]
DEFAULT_PRESET: Preset = "veryfast"


@dataclass(frozen=True)
class Open:
    """Begin run `run_id`'s video, the file `name` in the video directory (made at its first
    frame, never over another file)."""

    run_id: int
    name: str
    frame_period_s: float


@dataclass(frozen=True)
class Frames:
    """A revolution's images for the run's video at `pts` (loop periods), of `shapes` (BGR
    uint8): their bytes follow on the pipe, one after another in one message."""

    run_id: int
    pts: tuple[int, ...]
    shapes: tuple[tuple[int, ...], ...]

    def images(self, data: bytes) -> list[np.ndarray]:
        """The images of the message that follows this one."""
        pixels = np.frombuffer(data, np.uint8)
        ends = np.cumsum([math.prod(shape) for shape in self.shapes])
        parts = np.split(pixels, ends[:-1])
        return [part.reshape(shape) for part, shape in zip(parts, self.shapes, strict=True)]


@dataclass(frozen=True)
class Dropped:
    """Frames of the run that never reached the encoder (the server's queue was full)."""

    run_id: int
    frames: int


@dataclass(frozen=True)
class End:
    """Close the run's video; `lead_in_frames` of its frames come before its first row."""

    run_id: int
    lead_in_frames: int


@dataclass(frozen=True)
class Encoded:
    """A run's video is closed: what it holds."""

    run_id: int
    status: str  # complete, empty (no frame reached it) or failed
    lead_in_frames: int
    frames: int
    dropped_frames: int
    width_px: int | None
    height_px: int | None
    bytes: int
    reason: str | None = None

    @classmethod
    def failed(
        cls,
        run_id: int,
        reason: str,
        lead_in_frames: int = 0,
        frames: int = 0,
        dropped_frames: int = 0,
    ) -> Encoded:
        return cls(run_id, "failed", lead_in_frames, frames, dropped_frames, None, None, 0, reason)


class _RunVideo:
    """One run's file as the encoder keeps it: opened at its first frame."""

    def __init__(self, root: Path, item: Open, preset: Preset) -> None:
        self.root, self.name, self.frame_period_s = root, item.name, item.frame_period_s
        self.preset = preset
        self.writer: VideoWriter | None = None
        self.dropped = 0
        self.reason: str | None = None

    def write(self, images: Iterable[tuple[int, np.ndarray]], count: int) -> None:
        """Encode the images; after a failure the video takes no frame (they count as dropped)."""
        from app.storage.video import VideoError, VideoWriter

        if self.reason is not None:
            self.dropped += count
            return
        try:
            if self.writer is None:
                path = video_path(self.root, self.name)
                self.writer = VideoWriter(path, self.frame_period_s, self.preset)
            for pts, image in images:
                self.writer.write(image, pts)
        except VideoError as error:
            log.exception("video %s failed", self.name)
            self.reason = f"{type(error).__name__}: {error}"
            self.dropped += count
            if self.writer is not None:
                self.writer.abandon()

    def end(self, run_id: int, lead_in: int) -> Encoded:
        from app.storage.video import VideoError

        frames = 0 if self.writer is None else self.writer.frames
        if self.reason is not None:
            return Encoded.failed(run_id, self.reason, lead_in, frames, self.dropped)
        if self.writer is None:
            return Encoded(run_id, "empty", lead_in, 0, self.dropped, None, None, 0)
        try:
            stats = self.writer.close()
        except VideoError as error:
            log.exception("video %s could not be finished", self.name)
            reason = f"{type(error).__name__}: {error}"
            return Encoded.failed(run_id, reason, lead_in, frames, self.dropped)
        return Encoded(
            run_id,
            "complete",
            lead_in,
            stats.frames,
            self.dropped,
            stats.width_px,
            stats.height_px,
            stats.bytes,
        )


def encode(
    root: Path,
    inbox: Connection,
    outbox: Connection,
    scheduling: Scheduling,
    preset: Preset = DEFAULT_PRESET,
) -> None:
    """The process: encode what the server sends until it says stop or is gone (its end of the
    pipe closed, killed say), then close every video it still holds, keeping what they have."""
    if scheduling == "idle":
        _yield_to_everything()
    else:
        os.nice(ENCODER_NICE)
    # Ctrl-C at the terminal reaches the whole process group: the server stops the encoder in
    # order, after its last frames, rather than have it die mid-file.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    videos: dict[int, _RunVideo] = {}
    with contextlib.suppress(EOFError, OSError):
        while (item := inbox.recv()) is not None:
            if isinstance(item, Open):
                videos[item.run_id] = _RunVideo(root, item, preset)
            elif isinstance(item, Frames):
                images = item.images(inbox.recv_bytes())
                if (video := videos.get(item.run_id)) is not None:
                    video.write(zip(item.pts, images, strict=True), len(images))
            elif isinstance(item, Dropped):
                if (video := videos.get(item.run_id)) is not None:
                    video.dropped += item.frames
            elif (video := videos.pop(item.run_id, None)) is not None:
                outbox.send(video.end(item.run_id, item.lead_in_frames))
    for run_id, video in videos.items():  # a run the server never ended: keep its file
        ended = video.end(run_id, 0)
        with contextlib.suppress(OSError):
            outbox.send(ended)


def _yield_to_everything() -> None:
    """Run only on CPU time no other task wants (Linux's SCHED_IDLE): any thread that wakes,
    the loop's first, takes the core at once. At niceness 10 alone, a waking loop still waited
    behind the encoder's time slice (at 20× real time its tick error p99 went from 0.93 to 2.94
    ms). When the machine is that busy, the queue fills and whole revolutions are dropped from
    the video and counted, rather than a tick delayed; on cores kept busy it gets no time."""
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, OSError):
        os.nice(ENCODER_NICE)
