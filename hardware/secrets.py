"""Secret rig values: what a rig file may hold that no status, fault, log, provenance or export
shows. A field typed `SecretStr` is shown as `**********`; a device path or URL as `SecretUrl`,
shown with its credentials redacted (`rtsp://admin:***@cam/stream`)."""

from __future__ import annotations

import re
from typing import Any

from pydantic import Secret

REDACTED = "***"
# user:password@ after a scheme (the password runs to the last @ before the path), and the
# values of query parameters that name a secret (?pwd=…, &token=…).
_USERINFO = re.compile(r"(?P<head>[A-Za-z][A-Za-z0-9+.-]*://[^\s/:@]*:)[^\s/]*@")
_QUERY = re.compile(
    r"(?P<head>[?&;](?:password|passwd|pwd|pass|secret|token|key|auth)=)[^&#;\s]*", re.IGNORECASE
)


def redact(text: str) -> str:
    """The text with every URL's password and secret query values replaced by ***."""
    return _QUERY.sub(rf"\g<head>{REDACTED}", _USERINFO.sub(rf"\g<head>{REDACTED}@", text))


def redact_json(value: Any) -> Any:
    """A JSON value (a run's provenance, say) with every string in it redacted."""
    if isinstance(value, str):
        return redact(value)
    if isinstance(value, dict):
        return {key: redact_json(item) for key, item in value.items()}
    if isinstance(value, list):
        return [redact_json(item) for item in value]
    return value


class SecretUrl(Secret[str]):
    """A device path or URL: `get_secret_value()` opens it; str, repr and JSON show it redacted."""

    def _display(self) -> str:
        return redact(self.get_secret_value())
