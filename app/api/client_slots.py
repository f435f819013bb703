"""Caps on long-lived clients (WS /api/live, the MJPEG stream): a slot per client, released at end.

A client past the cap is turned away with the reason: 429 for the stream, close code 1013
("try again later") for the WebSocket. Each counter is used from the event loop only.
"""

from __future__ import annotations

from fastapi import HTTPException
from fastapi.responses import StreamingResponse
from starlette.types import Receive, Scope, Send


class ClientSlots:
    """At most `capacity` clients of one kind at once; `setting` names the knob that sets it."""

    def __init__(self, capacity: int, what: str, setting: str) -> None:
        self.capacity = capacity
        self.in_use = 0
        self._what = what
        self._setting = setting

    @property
    def full_reason(self) -> str:
        return f"too many {self._what}: at most {self.capacity} at once ({self._setting})"

    def acquire(self) -> bool:
        if self.in_use >= self.capacity:
            return False
        self.in_use += 1
        return True

    def acquire_or_429(self) -> None:
        if not self.acquire():
            raise HTTPException(429, self.full_reason)

    def release(self) -> None:
        self.in_use -= 1


class SlotStreamingResponse(StreamingResponse):
    """A stream that gives its client slot back when it ends, however it ends."""

    def __init__(self, slots: ClientSlots, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._slots = slots

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        try:
            await super().__call__(scope, receive, send)
        finally:
            self._slots.release()
