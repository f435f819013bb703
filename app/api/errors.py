"""The error body every route answers with, and the OpenAPI declaration of each error status.

Routes declare their statuses through `errors(...)`, so the schema (and the fuzzer reading it)
knows every status a route can return and that its body is `ErrorOut`.
"""

from __future__ import annotations

import json
from typing import Any

from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, ConfigDict
from starlette.exceptions import HTTPException
from starlette.requests import Request
from starlette.responses import JSONResponse
from starlette.routing import Match

from app.api.edge import SECURITY_HEADERS


class ValidationErrorItem(BaseModel):
    """One problem with the request; `loc` names where, e.g. ["body", "theta"]."""

    model_config = ConfigDict(extra="allow")

    loc: list[str | int]
    msg: str
    type: str


class ErrorOut(BaseModel):
    """`detail`: a message, or (422) the list of what is wrong with the request."""

    detail: str | list[ValidationErrorItem]


HTTP_METHODS = ("GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS")
ERROR_DESCRIPTIONS = {
    400: "the Host header is not one this server answers to",
    401: "no valid credentials",
    403: "a viewer's or a cross-site request, or a signed-in change without its CSRF token",
    404: "no such id",
    409: "the rig's state does not allow it (a run is on, e-stop, drivers still lost)",
    413: "the request body is over the limit (GYRE_MAX_BODY_BYTES)",
    422: "a parameter is invalid; the field is named",
    429: "too many clients of this stream at once, or too many wrong tokens at sign-in",
    503: "not available yet (no camera frame) or the fit worker died",
}


def errors(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """`responses=` for these error statuses, each with ErrorOut as its body."""
    return {
        status: {"model": ErrorOut, "description": ERROR_DESCRIPTIONS[status]}
        for status in statuses
    }


async def method_not_allowed(request: Request, error: HTTPException) -> JSONResponse:
    """405 with every method of the path in `Allow`: a path's methods may be separate routes
    (GET and PUT /api/vision/thresholds), and Starlette names only the first one's."""
    allowed = [
        method
        for method in HTTP_METHODS
        if any(
            route.matches({**request.scope, "method": method})[0] is Match.FULL
            for route in request.app.router.routes
        )
    ]
    return JSONResponse(
        {"detail": "Method Not Allowed"}, 405, headers={"Allow": ", ".join(allowed)}
    )


async def internal_error(_request: Request, _error: Exception) -> JSONResponse:
    """500 as JSON with the security headers: Starlette answers it outside every middleware, so
    the edge's headers would not reach it."""
    return JSONResponse({"detail": "Internal Server Error"}, 500, headers=SECURITY_HEADERS)


class AsciiJSONResponse(JSONResponse):
    """JSON with every non-ASCII character escaped: a 422 echoes the input, and a JSON string may
    hold an unpaired surrogate (`"\\ud800"`), which UTF-8 cannot encode."""

    def render(self, content: Any) -> bytes:
        return json.dumps(content, allow_nan=False, separators=(",", ":")).encode("ascii")


async def invalid_request(_request: Request, error: RequestValidationError) -> JSONResponse:
    """FastAPI's 422, whatever the input it echoes."""
    return AsciiJSONResponse({"detail": jsonable_encoder(error.errors())}, 422)
