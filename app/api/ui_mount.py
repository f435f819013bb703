"""The built UI's files at `/`, for every path but the API's.

A Mount at `/` matches any path in full, and a full match beats a route that matches the path
but not the method: with the UI mounted, `GET /api/rig/stop` (POST only) would be the UI's
404 rather than the router's 405 naming the path's methods in `Allow`. Paths under /api are
therefore never the UI's.
"""

from __future__ import annotations

from pathlib import Path

from fastapi.staticfiles import StaticFiles
from starlette.routing import Match, Mount
from starlette.types import Scope

API_PREFIX = "/api"


class UiMount(Mount):
    def matches(self, scope: Scope) -> tuple[Match, Scope]:
        path = scope.get("path", "")
        if path == API_PREFIX or path.startswith(API_PREFIX + "/"):
            return Match.NONE, {}
        return super().matches(scope)


def ui_mount(directory: Path) -> UiMount:
    return UiMount("/", app=StaticFiles(directory=directory, html=True))
