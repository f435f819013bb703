"""Caps on long-lived clients (WS /api/live, the MJPEG stream): a slot per client, released at end.

Of each cap, `reserved` slots are the operator's alone: viewers, however many, leave the
operator room to watch. A client past the cap is turned away with the reason: 429 for the
stream, close code 1013 ("try again later") for the WebSocket. Each counter is used from the
event loop only.
"""

from __future__ import annotations

from fastapi import HTTPException
from fastapi.responses import StreamingResponse
from starlette.types import Receive, Scope, Send

from app.api.security import Role

RESERVED_SETTING = "GYRE_OPERATOR_RESERVED_CLIENTS"


class ClientSlots:
    """At most `capacity` clients of one kind at once, viewers at most `capacity - reserved`;
    `setting` names the knob that sets the capacity."""

    def __init__(self, capacity: int, reserved: int, what: str, setting: str) -> None:
        self.capacity = capacity
        self.reserved = reserved
        self.in_use = 0
        self._what = what
        self._setting = setting

    def limit(self, role: Role) -> int:
        return self.capacity if role is Role.OPERATOR else self.capacity - self.reserved

    def full_reason(self, role: Role) -> str:
        if role is Role.OPERATOR:
            return f"too many {self._what}: at most {self.capacity} at once ({self._setting})"
        return (
            f"too many {self._what}: at most {self.limit(role)} viewers at once "
            f"({self._setting}, of which {RESERVED_SETTING} are the operator's)"
        )

    def acquire(self, role: Role) -> bool:
        if self.in_use >= self.limit(role):
            return False
        self.in_use += 1
        return True

    def acquire_or_429(self, role: Role) -> None:
        if not self.acquire(role):
            raise HTTPException(429, self.full_reason(role))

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
