"""Fan-out of live messages to WebSocket clients: one bounded queue per client, oldest dropped."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

import pydantic_core

CLIENT_QUEUE_SIZE = 256
Encode = Callable[[dict[str, Any]], bytes]


class Broadcaster:
    """Messages handed over from any thread reach every client's queue on the event loop.

    `publish` never blocks: without clients it returns at once; otherwise it schedules the
    fan-out on the event loop, where `encode` writes the message once as JSON for all clients
    and a full client queue loses its oldest message.
    """

    def __init__(
        self,
        loop: asyncio.AbstractEventLoop,
        encode: Encode = pydantic_core.to_json,
        queue_size: int = CLIENT_QUEUE_SIZE,
    ):
        self._loop = loop
        self._encode = encode
        self._queue_size = queue_size
        self._clients: set[asyncio.Queue[str | None]] = set()
        self._closed = False
        self.dropped = 0

    def publish(self, message: dict[str, Any]) -> None:
        """Thread-safe: hand one message to all clients."""
        if self._clients and not self._closed:
            self._loop.call_soon_threadsafe(self._fan_out, message)

    def subscribe(self) -> asyncio.Queue[str | None]:
        queue: asyncio.Queue[str | None] = asyncio.Queue(self._queue_size)
        self._clients.add(queue)
        return queue

    def unsubscribe(self, queue: asyncio.Queue[str | None]) -> None:
        self._clients.discard(queue)

    def close(self) -> None:
        """End every client's stream (each queue gets None)."""
        self._closed = True
        for queue in self._clients:
            self._put(queue, None)

    def _fan_out(self, message: dict[str, Any]) -> None:
        if self._closed:
            return
        text = self._encode(message).decode()
        for queue in self._clients:
            self._put(queue, text)

    def _put(self, queue: asyncio.Queue[str | None], item: str | None) -> None:
        if queue.full():
            queue.get_nowait()
            self.dropped += 1
        queue.put_nowait(item)
