"""The camera: the newest frame with its detection drawn, as a JPEG or an MJPEG stream."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator

import cv2
import numpy as np
from fastapi import APIRouter, HTTPException, Response
from fastapi.responses import StreamingResponse
from starlette.concurrency import run_in_threadpool

from app.api.deps import RigDep
from app.service.rig_service import RigService
from app.vision.detect import Detection
from hardware.interfaces import Frame

router = APIRouter(tags=["camera"])
BOUNDARY = "frame"
MAX_STREAM_FPS = 30.0
BALL_BGR = (0, 200, 255)
PATCH_BGR = (255, 0, 255)
H_BGR = (255, 255, 255)


def draw_detection(image: np.ndarray, detection: Detection | None) -> None:
    """Draw the ball, the patch and the H segment between them onto a BGR image in place."""
    if detection is None:
        return
    points = {"ball": detection.ball_px, "patch": detection.patch_px}
    for name, colour in (("ball", BALL_BGR), ("patch", PATCH_BGR)):
        if points[name] is not None:
            cv2.circle(image, _pixel(points[name]), 6, colour, 1, cv2.LINE_AA)
    if detection.ok:
        cv2.line(image, _pixel(points["ball"]), _pixel(points["patch"]), H_BGR, 1, cv2.LINE_AA)


def annotated_jpeg(frame: Frame, detection: Detection | None) -> bytes:
    """The frame as JPEG with the ball, the patch and the H segment between them drawn."""
    image = frame.image.copy()
    draw_detection(image, detection)
    ok, encoded = cv2.imencode(".jpg", image)
    if not ok:
        raise RuntimeError("JPEG encoding failed")
    return encoded.tobytes()


def _pixel(point: tuple[float, float]) -> tuple[int, int]:
    return round(point[0]), round(point[1])


def newest_frame(rig: RigService) -> tuple[Frame, Detection | None]:
    frame = rig.loop.last_frame
    if frame is None:
        raise HTTPException(503, "no camera frame yet")
    return frame, rig.loop.last_detection


async def _mjpeg(rig: RigService) -> AsyncIterator[bytes]:
    interval_s = max(rig.loop.clock.period_s / rig.settings.sim_speed, 1.0 / MAX_STREAM_FPS)
    last_index = None
    while True:
        frame, detection = rig.loop.last_frame, rig.loop.last_detection
        if frame is not None and frame.index != last_index:
            last_index = frame.index
            jpeg = await run_in_threadpool(annotated_jpeg, frame, detection)
            yield (
                f"--{BOUNDARY}\r\nContent-Type: image/jpeg\r\n"
                f"Content-Length: {len(jpeg)}\r\n\r\n".encode()
                + jpeg
                + b"\r\n"
            )
        await asyncio.sleep(interval_s)


@router.get("/camera.jpg", response_class=Response)
def camera_jpeg(rig: RigDep) -> Response:
    return Response(annotated_jpeg(*newest_frame(rig)), media_type="image/jpeg")


@router.get("/camera.mjpg", response_class=StreamingResponse)
def camera_mjpeg(rig: RigDep) -> StreamingResponse:
    newest_frame(rig)
    return StreamingResponse(
        _mjpeg(rig), media_type=f"multipart/x-mixed-replace; boundary={BOUNDARY}"
    )
