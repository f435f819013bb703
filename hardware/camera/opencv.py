"""An OpenCV camera: a device read by a thread that keeps only the newest frame, or a replay."""

from __future__ import annotations

import logging
import math
import threading
import time
from pathlib import Path
from typing import Annotated, Literal
from urllib.parse import quote, urlsplit, urlunsplit

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, SecretStr, model_validator

from hardware.interfaces import Camera, DriverFault, Frame
from hardware.secrets import SecretUrl

log = logging.getLogger(__name__)

# What a camera of a rig can mean: an image side (px) from a thumbnail to 4K, a frame rate of a
# high-speed camera at most, a wait for one frame that a tick may spend.
MIN_SIDE_PX, MAX_SIDE_PX = 16, 4096
MAX_FPS = 1000.0
MAX_FRAME_TIMEOUT_S = 10.0
MAX_DEVICE_INDEX = 63


class OpenCVCameraConfig(BaseModel):
    """A device index, a device path or URL, or a video file to replay.

    `replay` applies to files: "realtime" paces frames at the file's frame rate on a reader
    thread, as a camera would; "on_demand" hands out the next frame on every `read_latest`, so a
    loop running as fast as the CPU allows sees every frame once. Resolution, fps and exposure
    are requested from live devices only; `exposure_raw` is in the backend's units (V4L2: 100 µs)
    and switches auto-exposure off.

    A source's credentials never show (hardware.secrets): not in a fault, a log line, the rig's
    status, a run's provenance or an export. `password` keeps a URL's password apart from it,
    for a source that names the user only (`rtsp://admin@cam/stream`).
    """

    # A refusal never echoes the section back: it may hold a URL's password.
    model_config = ConfigDict(
        extra="forbid", frozen=True, allow_inf_nan=False, hide_input_in_errors=True
    )

    source: Annotated[int, Field(ge=0, le=MAX_DEVICE_INDEX)] | SecretUrl = 0
    password: SecretStr | None = None
    width_px: int | None = Field(None, ge=MIN_SIDE_PX, le=MAX_SIDE_PX)
    height_px: int | None = Field(None, ge=MIN_SIDE_PX, le=MAX_SIDE_PX)
    fps: float | None = Field(None, gt=0, le=MAX_FPS)
    exposure_raw: float | None = None  # finite; its range is the backend's
    replay: Literal["realtime", "on_demand"] = "realtime"
    frame_timeout_s: float = Field(1.0, gt=0, le=MAX_FRAME_TIMEOUT_S)

    @model_validator(mode="after")
    def _password_has_a_user(self) -> OpenCVCameraConfig:
        if self.password is not None and urlsplit(self.location).username is None:
            raise ValueError("password needs a source URL that names the user (rtsp://user@…)")
        return self

    @property
    def location(self) -> str:
        """The source as written in the rig file (credentials and all): only OpenCV sees it."""
        source = self.source
        return str(source) if isinstance(source, int) else source.get_secret_value()

    @property
    def label(self) -> str:
        """The source as shown: its credentials redacted."""
        return str(self.source)

    def opened(self) -> int | str:
        """What OpenCV opens: a device index, or the path or URL with `password` filled in."""
        location = self.location
        if location.isdigit():
            return int(location)
        if self.password is None:
            return location
        parts = urlsplit(location)
        host = parts.netloc.rpartition("@")[2]
        user = parts.netloc.rpartition("@")[0].partition(":")[0]
        password = quote(self.password.get_secret_value(), safe="")
        return urlunsplit(parts._replace(netloc=f"{user}:{password}@{host}"))


class OpenCVCamera(Camera):
    """`read_latest` returns each frame at most once: the newest one not yet returned.

    It waits up to `frame_timeout_s` for a new frame, so the loop ticks with the camera, and
    raises DriverFault when none comes. The end of a video file is a DriverFault too, not a loop
    back to the start: a replay that jumped back would feed the recorder a discontinuity as if
    the ball had moved, so the rig holds instead. `Frame.t_s` is time.monotonic() at capture,
    except in on-demand replay, where it is the frame's time in the file. `connect=False` builds
    it closed (every read faults) until `reconnect`.
    """

    def __init__(self, config: OpenCVCameraConfig, connect: bool = True) -> None:
        self.config = config
        self.read_timeout_s = config.frame_timeout_s
        self.is_file = not isinstance(config.source, int) and Path(config.location).is_file()
        self.label = config.label
        self._source = config.opened()
        self._lock = threading.Lock()
        self._new_frame = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._capture: cv2.VideoCapture | None = None
        self._captured_s: float | None = None
        if connect:
            self._open()

    @property
    def on_demand(self) -> bool:
        return self.is_file and self.config.replay == "on_demand"

    @property
    def frame_age_s(self) -> float:
        """Seconds since the newest frame was captured (inf before the first one); read without
        the lock, which a replayed file's read holds while it decodes."""
        captured_s = self._captured_s
        return math.inf if captured_s is None else time.monotonic() - captured_s

    def _open(self) -> None:
        """Open the source and, unless replaying on demand, start the reader thread."""
        capture = cv2.VideoCapture(self._source)
        if not capture.isOpened():
            raise DriverFault(f"cannot open camera {self.label!r}")
        if not self.is_file:
            self._request_settings(capture)
        self.width_px = int(capture.get(cv2.CAP_PROP_FRAME_WIDTH))
        self.height_px = int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
        self.fps = float(capture.get(cv2.CAP_PROP_FPS))
        if self.is_file and not self.on_demand and not self.fps > 0:
            capture.release()
            raise DriverFault(f"video file {self.label!r} has no frame rate to replay at")
        self.dropped_frames = 0
        self._latest: Frame | None = None
        self._latest_returned = False
        self._captured_s: float | None = None
        self._ended = False
        self._next_index = 0
        self._new_frame.clear()
        if self.on_demand:
            self._capture = capture
            return
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=self._read_continuously,
            args=(capture, self._stop),
            name=f"camera-{self.label}",
            daemon=True,
        )
        self._thread.start()

    def read_latest(self) -> Frame:
        if self.on_demand:
            return self._read_next_from_file()
        if self._thread is None:
            raise DriverFault(f"camera {self.label!r} is closed")
        if not self._new_frame.wait(self.config.frame_timeout_s):
            raise DriverFault(
                f"camera {self.label!r} delivered no frame for {self.config.frame_timeout_s} s"
            )
        with self._lock:
            if self._latest is None or self._latest_returned:
                raise DriverFault(f"end of video file {self.label!r}")
            self._latest_returned = True
            if not self._ended:
                self._new_frame.clear()
            return self._latest

    def reconnect(self) -> None:
        self.close()
        self._open()

    def close(self) -> None:
        """Stop the reader; a thread stuck in the driver releases the device when it returns."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            if self._thread.is_alive():
                log.warning("camera %r reader did not stop within 2 s", self.label)
            self._thread = None
        with self._lock:  # never release a capture that a replay read is still using
            if self._capture is not None:
                self._capture.release()
                self._capture = None

    def _request_settings(self, capture: cv2.VideoCapture) -> None:
        capture.set(cv2.CAP_PROP_BUFFERSIZE, 1)
        requests = [
            (cv2.CAP_PROP_FRAME_WIDTH, self.config.width_px),
            (cv2.CAP_PROP_FRAME_HEIGHT, self.config.height_px),
            (cv2.CAP_PROP_FPS, self.config.fps),
        ]
        if self.config.exposure_raw is not None:
            requests += [
                (cv2.CAP_PROP_AUTO_EXPOSURE, 1),
                (cv2.CAP_PROP_EXPOSURE, self.config.exposure_raw),
            ]
        for prop, value in requests:
            if value is not None and not capture.set(prop, value):
                log.warning("camera %r refused property %d = %s", self.label, prop, value)

    def _read_next_from_file(self) -> Frame:
        with self._lock:
            if self._capture is None:
                raise DriverFault(f"camera {self.label!r} is closed")
            ok, image = self._capture.read()
            if not ok:
                raise DriverFault(f"end of video file {self.label!r}")
            index = self._next_index
            self._next_index += 1
            self._captured_s = time.monotonic()
            return Frame(image=image, t_s=index / self.fps if self.fps > 0 else 0.0, index=index)

    def _read_continuously(self, capture: cv2.VideoCapture, stop: threading.Event) -> None:
        """Drain the driver so its buffer never holds a stale frame; pace files at their fps."""
        start_s = time.monotonic()
        period_s = 1.0 / self.fps if self.is_file else 0.0
        index = 0
        try:
            while not stop.is_set():
                ok, image = capture.read()
                if not ok:
                    if self.is_file:
                        with self._lock:
                            self._ended = True
                            self._new_frame.set()
                        return
                    stop.wait(0.01)
                    continue
                if stop.wait(max(0.0, start_s + index * period_s - time.monotonic())):
                    return
                self._publish(image, index, stop)
                index += 1
        finally:
            capture.release()

    def _publish(self, image: np.ndarray, index: int, stop: threading.Event) -> None:
        now_s = time.monotonic()
        with self._lock:
            if stop.is_set():
                return
            if self._latest is not None and not self._latest_returned:
                self.dropped_frames += 1
            self._latest = Frame(image=image, t_s=now_s, index=index)
            self._latest_returned = False
            self._captured_s = now_s
            self._new_frame.set()
