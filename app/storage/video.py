"""A run's video file: H.264 written and read with PyAV, each frame at its place on the run's
timeline (its `pts` counted in loop periods), so that a frame's row finds its image again.

Why PyAV's libx264 and not OpenCV's VideoWriter (`benchmarks/video_codecs.py` measures both on
the simulated camera's frames; when this was written, on a loaded 2-core machine): OpenCV's wheel
has no H.264 encoder (`avc1` does not open), only MPEG-4 Part 2 (`mp4v`) in 4:2:0, which no
browser plays and which moves a frame's H by more than a pixel once decoded; it is cheap (0.12 ms a
frame, 20 MB an hour). libx264 in 4:4:4 (colour at full resolution: the vision classifies pixels
by R − G, and 4:2:0 halves colour's resolution) with `tune=psnr` (no psycho-visual shaping of
edges) at CRF 14 keeps every frame's `ok` and its H within 0.2 px, for 1.3 ms a frame and about
200 MB an hour of the simulated rig's 160 × 120 camera (a 640 × 480 camera: 9 ms, 740 MB), and
Chromium plays it. What no lossy codec keeps is a frame in which the ball or the patch shows as
two blobs of (nearly) one size, e.g. cut in two by the arm: which is the largest is then a coin
its noise can flip, and H jumps by the distance of the halves (tests/video_frames.py).
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import av
import av.error
import numpy as np

from app.storage.video_encoder import DEFAULT_PRESET, Preset

log = logging.getLogger(__name__)
av.logging.set_level(av.logging.ERROR)  # x264's statistics at every close are not news

CODEC = "libx264"
# No B-frames: every frame is shown at the time it is stored, which a fragmented MP4 (no edit
# list) needs for a browser to show frame k at k periods; they would save 9 %.
# The preset (x264's speed against bytes) is the writer's: Settings.video_preset.
CODEC_OPTIONS = {"crf": "14", "tune": "psnr", "bf": "0"}
PIXEL_FORMAT = "yuv444p"
# Fragmented MP4, a fragment per key frame: a file cut short (the server killed mid-run) is
# readable up to its last fragment, and a browser plays it as it is.
CONTAINER_OPTIONS = {"movflags": "frag_keyframe+empty_moov+default_base_moof"}
# The container's clock: 90 kHz, MPEG's, fine enough for any loop period (10 ms … 2 s).
TIME_BASE = Fraction(1, 90_000)
# A key frame at least this often (frames): a seek decodes at most this many.
KEY_FRAME_INTERVAL = 32
VideoError = (av.error.FFmpegError, OSError, ValueError)


@dataclass(frozen=True)
class VideoStats:
    """What a closed video file holds."""

    frames: int
    width_px: int | None
    height_px: int | None
    bytes: int


class VideoWriter:
    """Writes BGR frames at their place on the run's timeline (`pts`, in loop periods).

    The file is created new (never over another), and the encoder runs on the calling thread,
    with one thread of its own: the caller is the encoder process (`video_encoder`), or a
    benchmark, never the loop.
    """

    def __init__(self, path: Path, frame_period_s: float, preset: Preset = DEFAULT_PRESET) -> None:
        self.path = path
        self.frame_period_s = frame_period_s
        self.preset = preset
        self.frames = 0
        self._last_pts = -1
        path.parent.mkdir(parents=True, exist_ok=True)
        self._file = path.open("xb")
        self._container: av.container.OutputContainer | None = None
        self._stream: av.VideoStream | None = None

    def _open(self, width_px: int, height_px: int) -> av.VideoStream:
        self._container = av.open(self._file, "w", format="mp4", options=CONTAINER_OPTIONS)
        rate = Fraction(1 / self.frame_period_s).limit_denominator(1000)
        options = CODEC_OPTIONS | {"preset": self.preset}
        stream = self._container.add_stream(CODEC, rate=rate, options=options)
        stream.width, stream.height, stream.pix_fmt = width_px, height_px, PIXEL_FORMAT
        stream.time_base = TIME_BASE
        stream.codec_context.time_base = TIME_BASE
        stream.codec_context.gop_size = KEY_FRAME_INTERVAL
        stream.codec_context.thread_count = 1
        self._stream = stream
        return stream

    def write(self, image: np.ndarray, pts: int) -> None:
        """Encode one BGR uint8 frame at `pts` (loop periods from the video's start; increasing).
        ValueError for a frame of another size than the first, or a pts not after the last."""
        if pts <= self._last_pts:
            raise ValueError(f"frame pts {pts} is not after the last one ({self._last_pts})")
        stream = self._stream
        if stream is None:
            stream = self._open(image.shape[1], image.shape[0])
        elif (image.shape[1], image.shape[0]) != (stream.width, stream.height):
            raise ValueError(
                f"a {image.shape[1]}×{image.shape[0]} frame in a "
                f"{stream.width}×{stream.height} video"
            )
        frame = av.VideoFrame.from_ndarray(image, format="bgr24")
        frame.pts = round(pts * self.frame_period_s / TIME_BASE)
        frame.time_base = TIME_BASE
        for packet in stream.encode(frame):
            self._container.mux(packet)
        self._last_pts = pts
        self.frames += 1

    def close(self) -> VideoStats:
        """Flush the encoder and finish the file (an empty one stays empty); its stats."""
        stream, container = self._stream, self._container
        try:
            if stream is not None and container is not None:
                for packet in stream.encode():
                    container.mux(packet)
                container.close()
        finally:
            self._file.close()
        width = None if stream is None else stream.width
        height = None if stream is None else stream.height
        return VideoStats(self.frames, width, height, self.path.stat().st_size)

    def abandon(self) -> None:
        """Close after an error, keeping whatever the file holds; never raises."""
        try:
            if self._container is not None:
                self._container.close()
        except VideoError:
            log.exception("video %s could not be finished", self.path)
        finally:
            self._file.close()


def read_video(path: Path, frame_period_s: float) -> Iterator[tuple[int, np.ndarray]]:
    """Every frame of the file as (pts in loop periods, BGR uint8 image), in order.
    VideoError if the file cannot be read."""
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        stream.thread_type = "AUTO"
        for frame in container.decode(stream):
            if frame.pts is None:
                continue
            yield (
                round(float(frame.pts * stream.time_base) / frame_period_s),
                frame.to_ndarray(format="bgr24"),
            )


class ImagesAtPts:
    """A video's frames (`read_video`) read along with rows that name them by pts, both in
    order: the image at each row's pts."""

    def __init__(self, frames: Iterator[tuple[int, np.ndarray]]) -> None:
        self._frames = frames
        self._next = next(self._frames, None)

    def at(self, pts: int | None) -> np.ndarray | None:
        """The image at `pts` (None: not in the video); frames before it are passed over."""
        if pts is None:
            return None
        while self._next is not None and self._next[0] < pts:
            self._next = next(self._frames, None)
        return self._next[1] if self._next is not None and self._next[0] == pts else None


def probe_video(path: Path) -> None:
    """VideoError unless the file is an MP4 holding an H.264 video stream (as Gyre writes)."""
    with av.open(str(path), format="mp4") as container:
        codecs = [stream.codec_context.name for stream in container.streams.video]
    if codecs != ["h264"]:
        raise ValueError(f"expected one H.264 video stream, found {codecs or 'none'}")
