"""Fan-out of live messages to WebSocket clients: one bounded queue per client, oldest dropped."""

from __future__ import annotations

import asyncio
import itertools
from collections import deque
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

    The fan-out hands the messages to one client per turn of the event loop, every message that
    client has not had yet, in order. Handed to all at once, a hundred clients' sends woke in
    one turn, and a request that arrived meanwhile waited behind all of them (GET /api/rig's
    p99 under a classroom of viewers, benchmarks/service_timing.py); now it waits behind one.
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
        # Each client's queue, and how many messages it has been handed (by sequence number).
        self._clients: dict[asyncio.Queue[str | None], int] = {}
        # The messages some client has not been handed yet; the first is number `_first`.
        self._messages: deque[str] = deque()
        self._first = 0
        self._handing_out = False
        self._closed = False
        self.dropped = 0

    def publish(self, message: dict[str, Any]) -> None:
        """Thread-safe: hand one message to all clients."""
        if self._clients and not self._closed:
            self._loop.call_soon_threadsafe(self._fan_out, message)

    def subscribe(self) -> asyncio.Queue[str | None]:
        """A new client's queue: it gets the messages published from now on."""
        queue: asyncio.Queue[str | None] = asyncio.Queue(self._queue_size)
        self._clients[queue] = self._end
        return queue

    def unsubscribe(self, queue: asyncio.Queue[str | None]) -> None:
        self._clients.pop(queue, None)

    def close(self) -> None:
        """End every client's stream (each queue gets None)."""
        self._closed = True
        for queue in self._clients:
            self._put(queue, None)

    @property
    def _end(self) -> int:
        """The sequence number the next message will have."""
        return self._first + len(self._messages)

    def _fan_out(self, message: dict[str, Any]) -> None:
        if self._closed:
            return
        self._messages.append(self._encode(message).decode())
        if not self._handing_out:
            self._handing_out = True
            self._hand_out(deque(self._clients))

    def _hand_out(self, waiting: deque[asyncio.Queue[str | None]]) -> None:
        """Bring the next client of `waiting` that is behind up to date, then give the event
        loop a turn; at the end of a pass, start another if a message came in meanwhile."""
        end = self._end
        while waiting and not self._closed:
            queue = waiting.popleft()
            had = self._clients.get(queue)  # None: it has gone
            if had is not None and had < end:
                for text in itertools.islice(self._messages, had - self._first, None):
                    self._put(queue, text)
                self._clients[queue] = end
                self._loop.call_soon(self._hand_out, waiting)
                return
        oldest = min(self._clients.values(), default=end)
        for _ in range(oldest - self._first):
            self._messages.popleft()
        self._first = oldest
        if oldest < end and not self._closed:
            self._loop.call_soon(self._hand_out, deque(self._clients))
        else:
            self._handing_out = False

    def _put(self, queue: asyncio.Queue[str | None], item: str | None) -> None:
        if queue.full():
            queue.get_nowait()
            self.dropped += 1
        queue.put_nowait(item)
