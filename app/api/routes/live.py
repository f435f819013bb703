"""The live stream: every frame, revolution and run change as JSON over a WebSocket (the
messages: app.api.live_schemas)."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Callable

from fastapi import APIRouter, WebSocket

from app.api.client_slots import ClientSlots
from app.api.security import CallerDep, still_signed_in
from app.service.broadcast import Broadcaster

router = APIRouter(tags=["live"])
# "Try again later": the server is at its cap of live clients.
TRY_AGAIN_LATER = 1013
# "Policy violation": the session the socket was opened with has ended.
SESSION_ENDED = 1008


async def _send_all(
    websocket: WebSocket, queue: asyncio.Queue[str | None], signed_in: Callable[[], bool]
) -> None:
    while (text := await queue.get()) is not None:
        if not signed_in():
            await websocket.close(SESSION_ENDED, "the session has ended; sign in again")
            return
        await websocket.send_text(text)
    await websocket.close(1001)


async def _until_disconnect(websocket: WebSocket) -> None:
    while (await websocket.receive())["type"] != "websocket.disconnect":
        pass


@router.websocket("/live")
async def live(websocket: WebSocket, caller: CallerDep) -> None:
    """The stream; past the caller's share of `max_live_clients` at once, closed with code 1013
    and the reason; once the session it was opened with ends, closed with 1008."""
    broadcaster = websocket.app.state.broadcaster
    slots: ClientSlots = websocket.app.state.live_slots
    await websocket.accept()
    if not slots.acquire(caller.role):
        await websocket.close(TRY_AGAIN_LATER, slots.full_reason(caller.role))
        return
    try:
        await _stream(websocket, broadcaster, still_signed_in(websocket, caller))
    finally:
        slots.release()


async def _stream(
    websocket: WebSocket, broadcaster: Broadcaster, signed_in: Callable[[], bool]
) -> None:
    queue = broadcaster.subscribe()
    tasks = [
        asyncio.create_task(_send_all(websocket, queue, signed_in)),
        asyncio.create_task(_until_disconnect(websocket)),
    ]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        broadcaster.unsubscribe(queue)
        for task in tasks:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
