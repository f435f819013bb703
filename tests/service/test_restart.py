"""Restart safety: a server killed with SIGKILL mid-exploration keeps every committed revolution."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from tests.service.server import running_server, start_server
from tests.waiting import wait_until

pytestmark = pytest.mark.slow

SIM_SPEED = 20.0
FRAMES_PER_REVOLUTION = 8


def test_sigkill_during_exploration_loses_at_most_the_revolution_in_flight(
    tmp_path: Path,
) -> None:
    db = tmp_path / "gyre.db"
    server = start_server(f"sqlite:///{db}", SIM_SPEED, tmp_path / "log")
    run_id = server.http.post("/api/runs/exploration", json={"schedule": "paper"}).json()["id"]
    committed = wait_until(
        lambda: server.http.get(f"/api/runs/{run_id}").json()["revolutions_done"],
        lambda done: done >= 30,
        "30 revolutions recorded",
    )
    looped = server.http.get("/api/rig").json()["run"]["revolutions_done"]
    server.kill()

    with running_server(f"sqlite:///{db}", SIM_SPEED, tmp_path / "log") as restarted:
        run = restarted.http.get(f"/api/runs/{run_id}").json()
        transitions = restarted.http.get(f"/api/runs/{run_id}/transitions").json()["items"]
        frames = restarted.http.get(f"/api/runs/{run_id}/frames", params={"limit": 1}).json()
    assert run["status"] == "aborted" and run["ended_at"] is not None
    assert len(transitions) == run["revolutions_done"] >= committed
    assert run["revolutions_done"] >= looped - 1
    assert [t["index"] for t in transitions] == list(range(len(transitions)))
    assert frames["total"] == FRAMES_PER_REVOLUTION * len(transitions)
    with sqlite3.connect(db) as connection:
        assert connection.execute("PRAGMA integrity_check").fetchone() == ("ok",)
