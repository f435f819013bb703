"""The newest camera frame as an annotated JPEG, encoded once per frame for every viewer."""

from __future__ import annotations

import asyncio

import cv2

from app.control.loop import ControlLoop
from app.vision.annotate import draw_detection
from app.vision.detect import Detection
from hardware.interfaces import Frame


def annotated_jpeg(frame: Frame, detection: Detection | None) -> bytes:
    """The frame as JPEG with the ball, the patch and the H segment between them drawn."""
    image = frame.image.copy()
    draw_detection(image, detection)
    ok, encoded = cv2.imencode(".jpg", image)
    if not ok:
        raise RuntimeError("JPEG encoding failed")
    return encoded.tobytes()


class CameraFeed:
    """Encodes the loop's newest frame lazily, at most once, in a worker thread (never on the loop
    thread nor the event loop), and hands the same bytes to every MJPEG client and camera.jpg.

    Used from the event loop only; `encoded` counts the encodings, for the benchmark.
    """

    def __init__(self, loop: ControlLoop) -> None:
        self._loop = loop
        self._index: int | None = None
        self._encoding: asyncio.Future[bytes] | None = None
        self.encoded = 0

    async def newest(self) -> tuple[int, bytes] | None:
        """(frame index, JPEG) of the newest frame, or None before the first frame."""
        frame, detection = self._loop.last_frame, self._loop.last_detection
        if frame is None:
            return None
        if self._encoding is None or self._index != frame.index:
            self._index = frame.index
            self._encoding = asyncio.ensure_future(
                asyncio.to_thread(annotated_jpeg, frame, detection)
            )
            self.encoded += 1
        # Shielded: a viewer that goes away must not cancel the encoding the others wait for.
        return frame.index, await asyncio.shield(self._encoding)
