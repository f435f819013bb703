"""The camera: the newest frame with its detection drawn, as a JPEG or an MJPEG stream."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator, Callable

from fastapi import APIRouter, HTTPException, Request, Response
from fastapi.responses import StreamingResponse

from app.api.client_slots import ClientSlots, SlotStreamingResponse
from app.api.deps import CameraFeedDep, RigDep
from app.api.errors import errors
from app.api.security import CallerDep, still_signed_in
from app.service.camera_feed import CameraFeed

router = APIRouter(tags=["camera"])
BOUNDARY = "frame"
MAX_STREAM_FPS = 30.0


async def newest_jpeg(feed: CameraFeed) -> tuple[int, bytes]:
    newest = await feed.newest()
    if newest is None:
        raise HTTPException(503, "no camera frame yet")
    return newest


async def _mjpeg(
    feed: CameraFeed, interval_s: float, signed_in: Callable[[], bool]
) -> AsyncIterator[bytes]:
    """Each new frame, until the session the stream was opened with ends."""
    last_index = None
    while signed_in():
        newest = await feed.newest()
        if newest is not None and newest[0] != last_index:
            last_index, jpeg = newest
            yield (
                f"--{BOUNDARY}\r\nContent-Type: image/jpeg\r\n"
                f"Content-Length: {len(jpeg)}\r\n\r\n".encode()
                + jpeg
                + b"\r\n"
            )
        await asyncio.sleep(interval_s)


@router.get(
    "/camera.jpg",
    response_class=Response,
    responses={200: {"content": {"image/jpeg": {}}, "description": "a JPEG"}, **errors(503)},
)
async def camera_jpeg(feed: CameraFeedDep) -> Response:
    _, jpeg = await newest_jpeg(feed)
    return Response(jpeg, media_type="image/jpeg")


@router.get(
    "/camera.mjpg",
    response_class=StreamingResponse,
    responses={
        200: {"content": {f"multipart/x-mixed-replace; boundary={BOUNDARY}": {}}},
        **errors(429, 503),
    },
)
async def camera_mjpeg(
    request: Request, rig: RigDep, feed: CameraFeedDep, caller: CallerDep
) -> StreamingResponse:
    """The stream; past the caller's share of `max_mjpeg_clients` streams at once, 429 with the
    reason; it ends with the session it was opened with."""
    await newest_jpeg(feed)
    slots: ClientSlots = request.app.state.mjpeg_slots
    slots.acquire_or_429(caller.role)
    interval_s = max(rig.frame_interval_s, 1.0 / MAX_STREAM_FPS)
    return SlotStreamingResponse(
        slots,
        _mjpeg(feed, interval_s, still_signed_in(request, caller)),
        media_type=f"multipart/x-mixed-replace; boundary={BOUNDARY}",
    )
