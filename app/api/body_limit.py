"""The request body limit: 413 JSON past `max_bytes`, whether declared or counted as it streams.

FastAPI's own `max_body_size` answers a declared oversize Content-Length in plain text, even
over a JSON error, so the API keeps this small ASGI middleware to keep errors `{"detail": …}`.
"""

from __future__ import annotations

from fastapi import HTTPException
from starlette.datastructures import Headers
from starlette.responses import JSONResponse
from starlette.types import ASGIApp, Message, Receive, Scope, Send


def too_large(max_bytes: int) -> str:
    return f"request body larger than {max_bytes} bytes"


class BodySizeLimit:
    """Refuse a body over `max_bytes`: at once when Content-Length says so, else once counted."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = Headers(scope=scope).get("content-length", "")
        if declared.isdigit() and int(declared) > self.max_bytes:
            await JSONResponse({"detail": too_large(self.max_bytes)}, 413)(scope, receive, send)
            return
        received = 0

        async def counted_receive() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    # Raised where the route reads its body; FastAPI answers it as JSON.
                    raise HTTPException(413, too_large(self.max_bytes))
            return message

        await self.app(scope, counted_receive, send)
