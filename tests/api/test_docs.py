"""The schema and the documentation pages: off unless asked, behind a token, nothing loaded from
elsewhere."""

from __future__ import annotations

import json
import re

from fastapi.testclient import TestClient

from app.api import openapi_dump
from app.api.docs import DOCS_CSP
from app.config import Settings
from app.main import create_app
from tests.api.utils import OPERATOR_HEADERS, VIEWER_TOKEN

DOCS_PAGES = ("/docs", "/redoc")


def test_the_docs_are_off_and_the_schema_needs_a_token(settings: Settings) -> None:
    with TestClient(create_app(settings)) as client:
        for path in DOCS_PAGES:
            assert client.get(path, headers=OPERATOR_HEADERS).status_code == 404, path
        assert client.get("/openapi.json").status_code == 401
        schema = client.get("/openapi.json", headers=OPERATOR_HEADERS)
        assert schema.status_code == 200 and schema.json() == client.app.openapi()


def test_with_docs_the_pages_need_a_token_and_load_only_from_the_server(
    settings: Settings,
) -> None:
    with TestClient(create_app(settings.model_copy(update={"docs": True}))) as client:
        viewer = {"Authorization": f"Bearer {VIEWER_TOKEN}"}
        for path in DOCS_PAGES:
            assert client.get(path).status_code == 401, path
            page = client.get(path, headers=viewer)
            assert page.status_code == 200 and page.headers["content-security-policy"] == DOCS_CSP
            addresses = re.findall(r'(?:src|href|url)\s*[=:]\s*["\']([^"\']+)', page.text)
            assert addresses and all(address.startswith("/") for address in addresses), addresses
            assert "http" not in page.text.lower()  # no absolute address at all
            for address in addresses:
                assert client.get(address).status_code == 401, address
                assert client.get(address, headers=viewer).status_code == 200, address
        assert '"validatorUrl": null' in client.get("/docs", headers=viewer).text
        outside = client.get("/docs/assets/..%2F..%2Fapp%2Fconfig.py", headers=viewer)
        assert outside.status_code == 404


def test_the_schema_is_dumped_without_a_server(capsys) -> None:
    openapi_dump.main()
    schema = json.loads(capsys.readouterr().out)
    assert "/api/rig" in schema["paths"] and "/docs" not in schema["paths"]
