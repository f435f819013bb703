"""Access settings: lists from the environment, and combinations refused with the reason."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from app.config import Settings, is_loopback


def test_lists_come_comma_separated_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("GYRE_ALLOWED_HOSTS", "lab-pc, lab-pc.local")
    monkeypatch.setenv("GYRE_CORS_ORIGINS", "http://Dash.example/,https://b.example:8443")
    settings = Settings()
    assert settings.allowed_hosts == ["lab-pc", "lab-pc.local"]
    assert settings.cors_origins == ["http://dash.example", "https://b.example:8443"]


def test_tokens_are_secret_in_reprs() -> None:
    settings = Settings(token="operator-secret", viewer_token="viewer-secret")
    assert "operator-secret" not in repr(settings) and "viewer-secret" not in str(settings)


@pytest.mark.parametrize(
    ("fields", "reason"),
    [
        ({"no_auth": True, "host": "0.0.0.0"}, "loopback only"),
        ({"no_auth": True, "host": "192.168.1.20"}, "loopback only"),
        ({"no_auth": True, "token": "t"}, "exclude each other"),
        ({"token": "same", "viewer_token": "same"}, "must differ"),
        ({"token": "  "}, "cannot be empty"),
    ],
)
def test_unsafe_or_ambiguous_access_is_refused(fields: dict, reason: str) -> None:
    with pytest.raises(ValidationError, match=reason) as refused:
        Settings(**fields)
    assert "'t'" not in str(refused.value) and "'same'" not in str(refused.value)  # no token


def test_no_auth_is_allowed_on_loopback_names() -> None:
    for host in ("127.0.0.1", "localhost", "::1", "127.0.0.2"):
        assert is_loopback(host) and Settings(no_auth=True, host=host).no_auth
    assert not is_loopback("0.0.0.0") and not is_loopback("lab-pc")
