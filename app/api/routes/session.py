"""Browser sessions: exchange a token for an HttpOnly session cookie and a CSRF token."""

from __future__ import annotations

import math

from fastapi import APIRouter, HTTPException, Request, Response
from pydantic import BaseModel, Field

from app.api.errors import errors
from app.api.security import (
    CSRF_COOKIE,
    SESSION_COOKIE,
    VIEWER_MAY_CALL,
    CallerDep,
    Role,
    authenticate,
)
from app.api.sign_in_limit import SignInLimit

# POST /api/session is the one /api route that takes no credentials: it is how one gets them.
sign_in_router = APIRouter(prefix="/session", tags=["session"])
router = APIRouter(prefix="/session", tags=["session"])
MAX_TOKEN_LENGTH = 1024


class SessionIn(BaseModel):
    token: str = Field(max_length=MAX_TOKEN_LENGTH, description="the operator or viewer token")


class SessionOut(BaseModel):
    role: Role
    csrf_token: str | None = Field(
        description="send it as X-CSRF-Token with every state change; null when the caller did "
        "not authenticate with the session cookie (a token header, or --no-auth)"
    )


@sign_in_router.post("", responses=errors(401, 429))
def sign_in(body: SessionIn, request: Request, response: Response) -> SessionOut:
    """Open a session: sets `gyre_session` (HttpOnly) and `gyre_csrf` (readable by the page)."""
    limit: SignInLimit = request.app.state.sign_in_limit
    client = request.client.host if request.client is not None else ""
    retry_after = limit.admit(client)
    if retry_after is not None:
        raise HTTPException(
            429,
            f"too many wrong tokens: at most {limit.max_failures} a minute "
            f"(GYRE_SIGN_IN_FAILURES_PER_MINUTE); try again in {retry_after} s",
            headers={"Retry-After": str(retry_after)},
        )
    caller = authenticate(request, body.token, None)  # a wrong token stays counted
    limit.succeeded(client)
    session = request.app.state.sessions.open(caller.role)
    secure = request.url.scheme == "https"
    max_age = math.ceil(request.app.state.sessions.lifetime_s)  # the server ends it then too
    for name, value, httponly in (
        (SESSION_COOKIE, session.id, True),
        (CSRF_COOKIE, session.csrf_token, False),
    ):
        response.set_cookie(
            name,
            value,
            max_age=max_age,
            httponly=httponly,
            samesite="strict",
            secure=secure,
            path="/",
        )
    return SessionOut(role=session.role, csrf_token=session.csrf_token)


@router.get("")
def read_session(caller: CallerDep) -> SessionOut:
    """Who the credentials belong to, and the session's CSRF token."""
    csrf_token = caller.session.csrf_token if caller.session is not None else None
    return SessionOut(role=caller.role, csrf_token=csrf_token)


@router.delete("", status_code=204, openapi_extra=VIEWER_MAY_CALL)
def sign_out(request: Request, response: Response, caller: CallerDep) -> None:
    """End the session (when the cookie authenticated the call) and clear both cookies."""
    if caller.session is not None:
        request.app.state.sessions.close(caller.session.id)
    for name in (SESSION_COOKIE, CSRF_COOKIE):
        response.delete_cookie(name, path="/", samesite="strict")
