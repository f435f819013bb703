"""Fits as bounded jobs: no pooled connection held while a fit waits, at most
GYRE_MAX_QUEUED_FITS waiting (then 429), identical fits joined, transitions read at the start.

Each test holds the fit worker on a job that reads a FIFO, so that fits queue behind it until
the test writes to it: the queue's states are then there to see, at no wall-clock cost.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from functools import partial
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.main import create_app
from app.storage.models import TransitionRow
from tests.api.conftest import FAST_SIM_SPEED
from tests.api.utils import (
    TEST_ACCESS,
    add_run_without_richer_features,
    getter,
    operator_client,
    wait_for_job,
)
from tests.waiting import wait_until

pytestmark = pytest.mark.slow
FIT = {"alpha": 1.0, "n_states": 3, "seeds": [0]}


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    settings = Settings(
        db_url=f"sqlite:///{tmp_path / 'gyre.db'}",
        sim_speed=FAST_SIM_SPEED,
        fit_warm_up=False,
        max_queued_fits=2,
        frontend_dir=tmp_path / "no-frontend",
        **TEST_ACCESS,
    )
    with operator_client(create_app(settings)) as client:
        yield client


@pytest.fixture
def run_id(client: TestClient) -> int:
    with client.app.state.session_factory.begin() as session:
        return add_run_without_richer_features(session).id


@contextmanager
def worker_held(client: TestClient, tmp_path: Path) -> Iterator[Future]:
    """The fit worker busy until the block ends: it reads a FIFO nobody writes before then."""
    gate = tmp_path / "gate"
    os.mkfifo(gate)
    held = client.portal.start_task_soon(
        client.app.state.fit_worker.run, partial(Path.read_bytes, gate)
    )
    try:
        yield held
    finally:
        with gate.open("wb") as release:
            release.write(b"go")
        held.result(timeout=60)


def job_exists(client: TestClient, job_id: int) -> bool:
    return client.get(f"/api/models/jobs/{job_id}").status_code == 200


def start_running(client: TestClient, body: dict) -> dict:
    """A fit job that has left the queue: it runs (behind the held worker)."""
    job = client.post("/api/models/jobs", json=body).json()
    return wait_until(
        getter(client, f"/api/models/jobs/{job['id']}"),
        lambda it: it["queue_position"] is None,
        what=f"fit job {job['id']} to leave the queue",
    )


def test_no_request_holds_a_pooled_connection_while_its_fit_waits(
    client: TestClient, run_id: int, tmp_path: Path
) -> None:
    """One fit waits for the held worker, two behind it in the queue (its bound: two)."""
    engine = client.app.state.session_factory.kw["bind"]
    fits = 3
    bodies = [{"run_ids": [run_id], **FIT, "alpha": float(i)} for i in range(fits)]
    with ThreadPoolExecutor(fits) as requests:
        with worker_held(client, tmp_path):
            answers = [requests.submit(client.post, "/api/models", json=bodies[0])]
            # Until the first has left the queue, a third fit would find it full (429).
            wait_until(
                getter(client, "/api/models/jobs/1"),
                lambda job: job.get("stage") == "reading transitions",
                what="the first fit to leave the queue",
            )
            answers += [requests.submit(client.post, "/api/models", json=b) for b in bodies[1:]]
            wait_until(lambda: job_exists(client, fits), what=f"{fits} fits to be taken")
            assert engine.pool.checkedout() == 0
        models = [answer.result(timeout=120) for answer in answers]
    assert [m.status_code for m in models] == [201] * fits, [m.text for m in models]
    assert sorted(m.json()["alpha"] for m in models) == [0.0, 1.0, 2.0]


def test_past_the_queue_bound_a_fit_is_429_and_identical_fits_join(
    client: TestClient, run_id: int, tmp_path: Path
) -> None:
    body = {"run_ids": [run_id], **FIT}
    with worker_held(client, tmp_path):
        running = start_running(client, body | {"alpha": 0.0})
        assert running["stage"] == "reading transitions" and running["status"] == "running"
        first = client.post("/api/models/jobs", json=body | {"alpha": 1.0})
        second = client.post("/api/models/jobs", json=body | {"alpha": 2.0})
        assert (first.status_code, second.status_code) == (202, 202)
        assert [first.json()["queue_position"], second.json()["queue_position"]] == [1, 2]
        assert first.json()["stage"] == "queued"
        full = client.post("/api/models/jobs", json=body | {"alpha": 3.0})
        assert full.status_code == 429 and "GYRE_MAX_QUEUED_FITS" in full.json()["detail"]
        assert int(full.headers["Retry-After"]) >= 1
        again = client.post("/api/models/jobs", json=body | {"alpha": 2.0})
        assert again.status_code == 202 and again.json()["id"] == second.json()["id"]
    done = [wait_for_job(client, job["id"]) for job in (running, first.json(), second.json())]
    assert [job["status"] for job in done] == ["done"] * 3
    synchronous = client.post("/api/models", json=body | {"alpha": 2.0})
    assert synchronous.status_code == 201 and synchronous.json()["id"] == done[2]["model_id"]
    assert client.post("/api/models/jobs", json=body | {"alpha": 1.0}).json() == done[1]


def test_a_queued_fit_reads_the_transitions_there_were_when_it_was_asked(
    client: TestClient, run_id: int, tmp_path: Path
) -> None:
    """Its transitions are read when it starts, up to those recorded when it was queued; a run
    that has grown since is another fit, not a join."""
    body = {"run_ids": [run_id], **FIT}
    with worker_held(client, tmp_path):
        start_running(client, body | {"alpha": 0.0})
        queued = client.post("/api/models/jobs", json=body).json()
        assert queued["queue_position"] == 1
        with client.app.state.session_factory.begin() as session:
            session.add_all(
                TransitionRow(
                    run_id=run_id,
                    index=30 + i,
                    action="a0",
                    cost=0.0,
                    start_h_bar=5.0,
                    h_bar=5.0,
                    start_features=[5.0, 0.0],
                    features=[5.0, 0.0],
                    valid=True,
                )
                for i in range(5)
            )
        grown = client.post("/api/models/jobs", json=body).json()
        assert grown["id"] != queued["id"]
    for job, transitions in ((queued, 30), (grown, 35)):
        ended = wait_for_job(client, job["id"])
        model = client.get(f"/api/models/{ended['model_id']}").json()
        assert model["transitions_used"] == transitions
        assert model["provenance"]["transitions"]["count"] == transitions
