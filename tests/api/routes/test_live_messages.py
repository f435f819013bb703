"""The live messages are the schema's: every message the server publishes validates against the
`LiveMessage` models, the OpenAPI schema names every kind, and the UI's types are generated."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.api.live_schemas import LIVE_MESSAGE, RevolutionMessage
from app.config import Settings
from app.main import create_app
from app.service.broadcast import Broadcaster
from app.service.fit_jobs import FitJobs
from tests.api.utils import operator_client, wait_for_run

FRONTEND_SRC = Path(__file__).resolve().parents[3] / "frontend" / "src"
KINDS = {"frame", "revolution", "run", "fit"}


@pytest.fixture
def published(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, Any]]:
    """Every message handed to the broadcaster, as published (before it is written as JSON)."""
    messages: list[dict[str, Any]] = []
    publish = Broadcaster.publish

    def keep(broadcaster: Broadcaster, message: dict[str, Any]) -> None:
        messages.append(message)
        publish(broadcaster, message)

    monkeypatch.setattr(Broadcaster, "publish", keep)
    return messages


@pytest.fixture
def client(published: list[dict[str, Any]], settings: Settings) -> Iterator[TestClient]:
    with operator_client(create_app(settings)) as client:
        yield client


def test_every_published_message_is_a_live_message(
    client: TestClient, published: list[dict[str, Any]]
) -> None:
    policy = client.post("/api/policies", json={"kind": "threshold", "theta": 27.0}).json()
    body = {"policy_id": policy["id"], "revolutions": 3, "alpha": 1.0}
    with client.websocket_connect("/api/live") as websocket:
        run = client.post("/api/runs/evaluation", json=body).json()
        wait_for_run(client, run["id"])
        jobs = FitJobs(client.app.state.broadcaster.publish)  # as the fit service's are
        job = jobs.create()
        jobs.update(job.id, stage="seed 1: grounded", done=1, total=3)
        jobs.fail(job.id, "no transitions", "run_ids")
        sent = [LIVE_MESSAGE.validate_json(websocket.receive_text()) for _ in range(20)]
    messages = [LIVE_MESSAGE.validate_python(m, from_attributes=True) for m in list(published)]
    assert {m.type for m in messages} == KINDS
    revolutions = [m for m in messages if isinstance(m, RevolutionMessage)]
    assert any(m.settling and m.run_id is None for m in revolutions)  # the holds before it
    assert [m.index for m in revolutions if m.run_id == run["id"]] == [0, 1, 2]
    assert sent and {m.type for m in sent} <= KINDS  # and as the stream writes them


def test_the_schema_names_every_live_message_and_the_ui_types_are_generated_from_it(
    settings: Settings,
) -> None:
    schemas = create_app(settings).openapi()["components"]["schemas"]
    assert set(schemas["LiveMessage"]["discriminator"]["mapping"]) == KINDS
    assert "settling" in schemas["RevolutionMessage"]["required"]
    generated = (FRONTEND_SRC / "api-schema.d.ts").read_text()
    revolution = re.search(r"\n {8}RevolutionMessage: \{\n(.*?)\n {8}\};", generated, re.S)
    assert revolution is not None and "settling: boolean;" in revolution.group(1)
    assert re.search(r"\n {8}LiveMessage: ", generated)
    types = (FRONTEND_SRC / "types.ts").read_text()
    assert 'export type LiveMessage = Schemas["LiveMessage"];' in types
    assert "interface" not in types  # no hand-written copy of a message
