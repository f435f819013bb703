"""No motion without recording: a database locked mid-run e-stops the rig of a real server,
which keeps answering, and every revolution the loop reported is written once it is free."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from tests.service.server import running_server
from tests.waiting import wait_until

pytestmark = [pytest.mark.slow, pytest.mark.timeout(180)]

SIM_SPEED = 20.0
FRAMES_PER_REVOLUTION = 8
GIVE_UP_S = 1.0


def test_a_database_locked_mid_run_estops_and_loses_no_revolution(tmp_path: Path) -> None:
    db = tmp_path / "gyre.db"
    env = {"GYRE_RECORD_GIVE_UP_S": str(GIVE_UP_S)}
    with running_server(f"sqlite:///{db}", SIM_SPEED, tmp_path / "log", env) as server:
        http = server.http
        run_id = http.post("/api/runs/exploration", json={"schedule": "paper"}).json()["id"]
        wait_until(
            lambda: http.get(f"/api/runs/{run_id}").json()["revolutions_done"] >= 10,
            what="10 revolutions recorded",
        )

        # Another process takes the write lock and keeps it past SQLite's busy timeout.
        lock = sqlite3.connect(db, isolation_level=None)
        lock.execute("BEGIN IMMEDIATE")
        looped = http.get("/api/rig").json()["run"]["revolutions_done"]
        rig = wait_until(
            lambda: http.get("/api/rig", timeout=2.0).json(),
            lambda rig: rig["mode"] == "estop",
            "the rig to stop when it cannot record",
            timeout_s=60,
            interval_s=0.1,
        )
        reason = rig["estop_reason"]
        assert reason.startswith("cannot record: database is locked"), reason
        assert rig["run"] is None and reason in rig["faults"]

        committed = [
            row[0]
            for row in lock.execute(
                "SELECT [index] FROM transitions WHERE run_id = ? ORDER BY [index]", (run_id,)
            )
        ]
        assert len(committed) >= 10 and committed == list(range(len(committed)))
        assert http.get(f"/api/runs/{run_id}").json()["status"] == "running"  # not written yet
        refused = http.post("/api/rig/reset")
        assert refused.status_code == 409 and "cannot record" in refused.json()["detail"]
        lock.execute("ROLLBACK")
        lock.close()

        run = wait_until(
            lambda: http.get(f"/api/runs/{run_id}").json(),
            lambda run: run["status"] != "running",
            "the run's end to be written",
            timeout_s=60,
            interval_s=0.1,
        )
        assert run["status"] == "failed" and run["reason"] == reason
        transitions = http.get(f"/api/runs/{run_id}/transitions").json()["items"]  # ≤ 530
        frames = http.get(f"/api/runs/{run_id}/frames", params={"limit": 1}).json()
        assert [t["index"] for t in transitions] == list(range(run["revolutions_done"]))
        assert len(transitions) >= max(looped, len(committed))
        assert frames["total"] == FRAMES_PER_REVOLUTION * len(transitions)
        wait_until(
            lambda: http.get("/api/rig").json()["stats"]["recorder_backlog"] == 0,
            what="the recorder to catch up",
        )
        assert http.post("/api/rig/reset").json()["mode"] == "idle"
