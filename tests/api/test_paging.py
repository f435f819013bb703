"""Paged lists: items, total, limit and offset, each list's maximum, and the streamed CSV."""

from __future__ import annotations

import csv
import io

import pytest
from fastapi.testclient import TestClient

from app.service.catalog import transitions_csv
from app.storage.models import Run, TransitionRow
from tests.api.test_limits import named_fields

# The documented page sizes (docs/api.md): (path, default limit, maximum limit).
LISTS = [
    ("/api/runs", 100, 1000),
    ("/api/models", 10, 20),
    ("/api/policies", 100, 1000),
    ("/api/runs/{run}/transitions", 1000, 10_000),
    ("/api/runs/{run}/frames", 500, 5000),
]


def stored_run(client: TestClient, revolutions: int) -> int:
    """A run with that many transitions written straight into the database."""
    with client.app.state.session_factory.begin() as session:
        run = Run(kind="exploration", status="completed", params={}, revolutions_done=revolutions)
        session.add(run)
        session.flush()
        session.add_all(
            TransitionRow(
                run_id=run.id,
                index=i,
                action=f"a{i % 2}",
                cost=5.0 * (i % 2),
                start_h_bar=float(i),
                h_bar=float(i + 1),
                start_features=[float(i)],
                features=[float(i + 1)],
                valid=i % 7 != 0,
            )
            for i in range(revolutions)
        )
        return run.id


@pytest.mark.parametrize(("path", "default", "maximum"), LISTS)
def test_every_list_is_a_page_with_its_documented_maximum(
    client: TestClient, path: str, default: int, maximum: int
) -> None:
    path = path.format(run=stored_run(client, 3))
    page = client.get(path).json()
    assert set(page) == {"items", "total", "limit", "offset"}
    assert page["limit"] == default and page["offset"] == 0 and len(page["items"]) <= default
    assert client.get(path, params={"limit": maximum}).status_code == 200
    assert "limit" in named_fields(client.get(path, params={"limit": maximum + 1}))
    assert "limit" in named_fields(client.get(path, params={"limit": 0}))
    assert "offset" in named_fields(client.get(path, params={"offset": -1}))
    assert "offset" in named_fields(client.get(path, params={"offset": 2**63}))


def test_pages_of_runs_and_policies_walk_the_list_newest_first(client: TestClient) -> None:
    runs = [stored_run(client, 0) for _ in range(5)]
    first = client.get("/api/runs", params={"limit": 2}).json()
    assert [r["id"] for r in first["items"]] == runs[::-1][:2] and first["total"] == 5
    last = client.get("/api/runs", params={"limit": 2, "offset": 4}).json()
    assert [r["id"] for r in last["items"]] == [runs[0]] and last["offset"] == 4
    assert client.get("/api/runs", params={"offset": 5}).json()["items"] == []
    for theta in (1.0, 2.0, 3.0):
        client.post("/api/policies", json={"kind": "threshold", "theta": theta})
    page = client.get("/api/policies", params={"limit": 1, "offset": 1}).json()
    assert page["total"] == 3 and [p["params"]["theta"] for p in page["items"]] == [2.0]


def test_transitions_are_paged_in_order(client: TestClient) -> None:
    run = stored_run(client, 25)
    page = client.get(f"/api/runs/{run}/transitions", params={"limit": 10, "offset": 20}).json()
    assert page["total"] == 25 and [t["index"] for t in page["items"]] == list(range(20, 25))


def test_the_csv_download_streams_every_transition_in_batches(client: TestClient) -> None:
    revolutions = 2500  # more than one batch (1000) of the server-side cursor
    run = stored_run(client, revolutions)
    response = client.get(f"/api/runs/{run}/transitions", params={"format": "csv"})
    assert response.status_code == 200 and response.headers["content-type"].startswith("text/csv")
    assert "content-length" not in response.headers  # streamed, not built whole
    rows = list(csv.DictReader(io.StringIO(response.text)))
    assert [int(row["index"]) for row in rows] == list(range(revolutions))
    assert rows[7] == {
        "index": "7",
        "start_h_bar": "7.0",
        "action": "a1",
        "h_bar": "8.0",
        "cost": "5.0",
        "valid": "False",
    }
    json_rows = client.get(f"/api/runs/{run}/transitions", params={"limit": 10_000}).json()
    assert [r["h_bar"] for r in json_rows["items"]] == [float(row["h_bar"]) for row in rows]
    factory = client.app.state.session_factory
    with factory() as session:
        chunks = list(transitions_csv(session, factory, run))
    assert len(chunks) >= 3 and "".join(chunks) == response.text


def test_an_empty_run_downloads_the_header_only(client: TestClient) -> None:
    run = stored_run(client, 0)
    response = client.get(f"/api/runs/{run}/transitions", params={"format": "csv"})
    assert response.text.splitlines() == ["index,start_h_bar,action,h_bar,cost,valid"]
