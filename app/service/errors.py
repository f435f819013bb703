"""The service's own errors: app/api maps each to one status (app.main), so no layer below the
routes knows HTTP."""

from __future__ import annotations


class NotFound(LookupError):
    """A stored thing a request names does not exist (404)."""


class Conflict(RuntimeError):
    """A request the rig's or the database's state refuses (409); the message says why."""
