"""Who is calling: tokens, session cookies with their CSRF tokens, and the operator/viewer roles.

One dependency, `authorize`, guards every /api route: it finds the caller's credentials
(`Authorization: Bearer`, `X-Api-Key`, or the session cookie from `POST /api/session`), compares
tokens in constant time, asks a cookie-authenticated state change for its CSRF token, and lets a
viewer do nothing but read, watch and press e-stop. Nothing below app/api knows about users.
"""

from __future__ import annotations

import enum
import hmac
import secrets
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Header, HTTPException
from fastapi.security import APIKeyCookie, APIKeyHeader, HTTPAuthorizationCredentials, HTTPBearer
from pydantic import SecretStr
from starlette.requests import HTTPConnection

from app.config import SESSION_LIFETIME_S, WILDCARD_HOSTS, Settings

SESSION_COOKIE = "gyre_session"
CSRF_COOKIE = "gyre_csrf"
CSRF_HEADER = "X-CSRF-Token"
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
# Marks a state-changing route a viewer may call (openapi_extra, so the schema says so too).
VIEWER_MAY_CALL_KEY = "x-gyre-viewer-may-call"
VIEWER_MAY_CALL = {VIEWER_MAY_CALL_KEY: True}

bearer_scheme = HTTPBearer(auto_error=False, description="the operator or viewer token")
api_key_scheme = APIKeyHeader(
    name="X-Api-Key", auto_error=False, description="the operator or viewer token"
)
cookie_scheme = APIKeyCookie(
    name=SESSION_COOKIE,
    auto_error=False,
    description=f"from POST /api/session; state changes also need the {CSRF_HEADER} header",
)


class Role(enum.StrEnum):
    OPERATOR = "operator"
    VIEWER = "viewer"


# Sessions kept per role: the viewers' sign-ins drop the oldest viewer sessions, never the
# operator's.
MAX_SESSIONS = {Role.OPERATOR: 100, Role.VIEWER: 1000}


@dataclass(frozen=True)
class BrowserSession:
    id: str
    role: Role
    csrf_token: str
    expires_at: float  # on the store's clock (time.monotonic)


@dataclass(frozen=True)
class Caller:
    """The authenticated caller; `session` is set when the session cookie authenticated it."""

    role: Role
    session: BrowserSession | None = None


class SessionStore:
    """Browser sessions in memory (a restart signs everyone out); past a role's cap its oldest
    session goes, and each ends `lifetime_s` after sign-in whatever the browser does with its
    cookie."""

    def __init__(
        self,
        capacity: Mapping[Role, int] = MAX_SESSIONS,
        lifetime_s: float = SESSION_LIFETIME_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._capacity = dict(capacity)
        self.lifetime_s = lifetime_s
        self._clock = clock
        self._sessions: dict[Role, OrderedDict[str, BrowserSession]] = {
            role: OrderedDict() for role in Role
        }
        self._lock = threading.Lock()

    def open(self, role: Role) -> BrowserSession:
        session = BrowserSession(
            secrets.token_urlsafe(32),
            role,
            secrets.token_urlsafe(32),
            self._clock() + self.lifetime_s,
        )
        with self._lock:
            sessions = self._sessions[role]
            sessions[session.id] = session
            while len(sessions) > self._capacity[role]:
                sessions.popitem(last=False)
        return session

    def get(self, session_id: str) -> BrowserSession | None:
        with self._lock:
            for sessions in self._sessions.values():
                session = sessions.get(session_id)
                if session is None:
                    continue
                if self._clock() >= session.expires_at:
                    del sessions[session_id]
                    return None
                return session
            return None

    def close(self, session_id: str) -> None:
        with self._lock:
            for sessions in self._sessions.values():
                sessions.pop(session_id, None)


NO_AUTH_WARNING = (
    "WARNING: --no-auth: no tokens; any program or web page on this machine that can reach "
    "the server can move the arm"
)


def generate_token() -> SecretStr:
    return SecretStr(secrets.token_urlsafe(32))


def ready_url(settings: Settings) -> str:
    """The UI's address with the operator token, to open in a browser on this machine."""
    host = "127.0.0.1" if settings.host in WILDCARD_HOSTS else settings.host
    if ":" in host:
        host = f"[{host}]"
    token = settings.token.get_secret_value() if settings.token is not None else ""
    return f"http://{host}:{settings.port}/?token={token}"


def same_secret(given: str, expected: str) -> bool:
    """Constant-time comparison, so response times say nothing about how much of it matched."""
    return hmac.compare_digest(given.encode(), expected.encode())


def role_of_token(settings: Settings, given: str) -> Role | None:
    """The role a token grants, or None; both tokens are always compared."""
    matches = {
        role: token is not None and same_secret(given, token.get_secret_value())
        for role, token in ((Role.OPERATOR, settings.token), (Role.VIEWER, settings.viewer_token))
    }
    return next((role for role, matched in matches.items() if matched), None)


def unauthorized(message: str) -> HTTPException:
    return HTTPException(401, message, headers={"WWW-Authenticate": "Bearer"})


def authenticate(connection: HTTPConnection, token: str | None, session_id: str | None) -> Caller:
    """The caller for a token (header) or a session id (cookie); a token given wins."""
    settings: Settings = connection.app.state.settings
    if settings.no_auth:
        return Caller(Role.OPERATOR)
    if token is not None:
        role = role_of_token(settings, token)
        if role is None:
            raise unauthorized("the token is not valid")
        return Caller(role)
    if session_id is not None:
        session = connection.app.state.sessions.get(session_id)
        if session is None:
            raise unauthorized("the session has ended; sign in again")
        return Caller(session.role, session)
    raise unauthorized(
        "sign in: send the token as 'Authorization: Bearer …' or 'X-Api-Key', "
        "or use the session cookie from POST /api/session"
    )


def changes_state(connection: HTTPConnection) -> bool:
    return connection.scope["type"] == "http" and connection.scope["method"] not in SAFE_METHODS


def viewer_may_call(connection: HTTPConnection) -> bool:
    extra = getattr(connection.scope.get("route"), "openapi_extra", None) or {}
    return bool(extra.get(VIEWER_MAY_CALL_KEY, False))


async def authorize(
    connection: HTTPConnection,
    bearer: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer_scheme)],
    api_key: Annotated[str | None, Depends(api_key_scheme)],
    session_id: Annotated[str | None, Depends(cookie_scheme)],
    csrf_token: Annotated[
        str | None,
        Header(
            alias=CSRF_HEADER,
            description="the session's CSRF token: required on state changes authorised by "
            "the session cookie",
        ),
    ] = None,
) -> Caller:
    """Authenticate the caller, then check CSRF (cookie only) and the viewer's limits."""
    token = bearer.credentials if bearer is not None else api_key
    caller = authenticate(connection, token, session_id)
    if not changes_state(connection):
        return caller
    if caller.session is not None and not (
        csrf_token is not None and same_secret(csrf_token, caller.session.csrf_token)
    ):
        raise HTTPException(
            403, f"a signed-in change needs the {CSRF_HEADER} header of the session"
        )
    if caller.role is Role.VIEWER and not viewer_may_call(connection):
        raise HTTPException(403, "a viewer may watch and press e-stop, nothing else")
    return caller


CallerDep = Annotated[Caller, Depends(authorize)]


def still_signed_in(connection: HTTPConnection, caller: Caller) -> Callable[[], bool]:
    """For a stream (WS /api/live, the MJPEG stream): whether its caller may still watch, asked
    before each message. A session's streams end with it (signed out, expired, or dropped past
    the cap); a token's last as long as the server."""
    if caller.session is None:
        return lambda: True
    sessions: SessionStore = connection.app.state.sessions
    session_id = caller.session.id
    return lambda: sessions.get(session_id) is not None
