"""Keep tokens out of the server's log: the UI is opened at `/?token=…`, and uvicorn logs the
path with its query of every request (`uvicorn.access`) and of every WebSocket (`uvicorn.error`)."""

from __future__ import annotations

import logging
import re
from urllib.parse import unquote_plus

# A query parameter: its name after `?` or `&`, its value up to the next `&` or the end of the
# path (uvicorn writes `"` as %22, so a quote or a space ends it).
QUERY_PARAMETER = re.compile(r"(?<=[?&])([^&=\s\"]*)=([^&\s\"]*)")
SCRUBBED = "…"
# Every logger uvicorn writes a request's path to.
REQUEST_LOGGERS = ("uvicorn.access", "uvicorn.error")


def _scrub_parameter(match: re.Match[str]) -> str:
    name = match.group(1)
    # The name as the UI reads it (URLSearchParams decodes it): `%74oken` is `token` too.
    if unquote_plus(name).lower() == "token":
        return f"{name}={SCRUBBED}"
    return match.group(0)


def scrub(text: str) -> str:
    """`text` with the value of every `token` query parameter replaced, however its name is
    percent-encoded."""
    return QUERY_PARAMETER.sub(_scrub_parameter, text)


class ScrubTokens(logging.Filter):
    """Scrub a log record's message and its string arguments (kept apart: uvicorn's access
    formatter reads the arguments by position)."""

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.msg, str):
            record.msg = scrub(record.msg)
        if isinstance(record.args, tuple):
            record.args = tuple(scrub(arg) if isinstance(arg, str) else arg for arg in record.args)
        return True


SCRUB_TOKENS = ScrubTokens()


def scrub_request_logs() -> None:
    """Install the filter on uvicorn's request loggers (once, however many apps are created)."""
    for name in REQUEST_LOGGERS:
        logging.getLogger(name).addFilter(SCRUB_TOKENS)
