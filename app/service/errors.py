"""The service's own errors: app/api maps each to one status (app.main; a route places an
Invalid's field in its body or query), so no layer below the routes knows HTTP."""

from __future__ import annotations


class NotFound(LookupError):
    """A stored thing a request names does not exist (404)."""


class Conflict(RuntimeError):
    """A request the rig's or the database's state refuses (409); the message says why."""


class Invalid(ValueError):
    """A request whose values the service cannot carry out (422); `field` names the request field
    it is about (say, an exploration longer than MAX_REVOLUTIONS)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message
