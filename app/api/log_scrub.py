"""Keep tokens out of the access log: the UI is opened at `/?token=…`, and uvicorn logs paths."""

from __future__ import annotations

import logging
import re

TOKEN_IN_QUERY = re.compile(r"([?&]token=)[^&\s]*", re.IGNORECASE)


class ScrubTokens(logging.Filter):
    """Replace the value of a `token` query parameter in a log record's arguments."""

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.args, tuple):
            record.args = tuple(
                TOKEN_IN_QUERY.sub(r"\1…", arg) if isinstance(arg, str) else arg
                for arg in record.args
            )
        return True


SCRUB_TOKENS = ScrubTokens()


def scrub_access_log() -> None:
    """Install the filter on uvicorn's access logger (once, however many apps are created)."""
    logging.getLogger("uvicorn.access").addFilter(SCRUB_TOKENS)
