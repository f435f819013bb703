"""No request holds a pooled database connection while its response goes out: a slow client (a
CSV download over a slow link, say) must not hold one of the pool's few connections."""

from __future__ import annotations

import asyncio

from fastapi.testclient import TestClient

from tests.api.utils import OPERATOR_TOKEN, explore


async def checked_out_while_answering(client: TestClient, path: str, query: bytes) -> list[int]:
    """Call the app for `path` with a client that stalls at each message of the response, and
    return how many pooled connections are checked out at each stall."""
    engine = client.app.state.session_factory.kw["bind"]
    seen: list[int] = []
    scope = {
        "type": "http",
        "asgi": {"version": "3.0"},
        "http_version": "1.1",
        "method": "GET",
        "scheme": "http",
        "path": path,
        "raw_path": path.encode(),
        "root_path": "",
        "query_string": query,
        "headers": [
            (b"host", b"testserver"),
            (b"authorization", f"Bearer {OPERATOR_TOKEN}".encode()),
        ],
        "client": ("127.0.0.1", 50000),
        "server": ("testserver", 80),
    }

    async def receive() -> dict:
        return {"type": "http.request", "body": b"", "more_body": False}

    async def send(message: dict) -> None:
        await asyncio.sleep(0)  # a slow client: the app waits here, its work done
        seen.append(engine.pool.checkedout())

    await client.app(scope, receive, send)
    return seen


def test_a_response_goes_out_with_no_pooled_connection_held(client: TestClient) -> None:
    run = explore(client, "a1*3,a0*2")
    path = f"/api/runs/{run['id']}"
    assert client.portal.call(checked_out_while_answering, client, path, b"") == [0, 0]
    transitions = client.portal.call(
        checked_out_while_answering, client, f"{path}/transitions", b""
    )
    assert set(transitions) == {0}
