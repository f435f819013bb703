"""The server's edge, before any route: a Host allowlist and an Origin check (HTTP and WebSocket).

A Host outside the allowlist is what DNS rebinding looks like (a foreign name resolving to this
machine): 400. A browser names the page that made a request in `Origin`; a page that is not the
server's own (nor an opted-in CORS origin) gets 403, for requests and WebSocket handshakes alike.
Requests without an Origin (command-line clients, same-origin navigation) pass. Every answer
also forbids framing (a page on another port of this host could otherwise put the signed-in UI
under its own buttons) and keeps the address, which may carry `?token=`, out of Referer headers.
"""

from __future__ import annotations

from collections.abc import Iterable
from urllib.parse import urlsplit

from starlette.datastructures import Headers, MutableHeaders
from starlette.responses import JSONResponse
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.config import WILDCARD_HOSTS

LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1")
SECURITY_HEADERS = {
    "X-Frame-Options": "DENY",
    "Content-Security-Policy": "frame-ancestors 'none'",
    "Referrer-Policy": "same-origin",
    "X-Content-Type-Options": "nosniff",
}


def host_name(host: str) -> str:
    """The name in a Host header or netloc, without its port or IPv6 brackets, lower-cased."""
    host = host.strip().lower()
    if host.startswith("["):
        return host[1:].partition("]")[0]
    return host.rpartition(":")[0] if host.count(":") == 1 else host


def allowed_host_names(bound_host: str, extra: Iterable[str]) -> frozenset[str]:
    names = {*LOOPBACK_NAMES, *(host_name(name) for name in extra)}
    if bound_host not in WILDCARD_HOSTS:
        names.add(host_name(bound_host))
    return frozenset(names)


def origin_netloc(origin: str) -> str | None:
    """The host[:port] of an Origin header, or None for "null" and anything that is not a URL."""
    parts = urlsplit(origin.strip().lower())
    return parts.netloc if parts.scheme in ("http", "https") and parts.netloc else None


class BrowserGuard:
    """Pure ASGI middleware: refuse foreign Hosts (400) and foreign Origins (403); add
    `SECURITY_HEADERS` to every HTTP answer that does not set its own."""

    def __init__(
        self,
        app: ASGIApp,
        bound_host: str,
        allowed_hosts: Iterable[str],
        cors_origins: Iterable[str],
    ) -> None:
        self.app = app
        self.host_names = allowed_host_names(bound_host, allowed_hosts)
        self.cors_origins = frozenset(cors_origins)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return

        async def send_with_headers(message: Message) -> None:
            if message["type"] in ("http.response.start", "websocket.http.response.start"):
                headers = MutableHeaders(scope=message)
                for name, value in SECURITY_HEADERS.items():
                    headers.setdefault(name, value)  # a page may tighten its own policy
            await send(message)

        refusal = self.refusal(Headers(scope=scope))
        if refusal is not None:
            await refusal(scope, receive, send_with_headers)
            return
        await self.app(scope, receive, send_with_headers)

    def refusal(self, headers: Headers) -> JSONResponse | None:
        host = headers.get("host", "")
        if host_name(host) not in self.host_names:
            return JSONResponse(
                {"detail": f"Host {host!r} is not allowed; start with --allowed-host to allow it"},
                status_code=400,
            )
        origin = headers.get("origin")
        if origin is not None and not self.origin_allowed(origin, host):
            return JSONResponse(
                {"detail": f"requests from the page at {origin!r} are not allowed"},
                status_code=403,
            )
        return None

    def origin_allowed(self, origin: str, host: str) -> bool:
        """The server's own origin (the netloc the client asked for), or an opted-in one."""
        netloc = origin_netloc(origin)
        if netloc is None:
            return False
        return netloc == host.strip().lower() or origin.strip().lower() in self.cors_origins
