"""Several servers on one database: one server per rig (a lease), each rig's data its own.

Runs on SQLite, and on PostgreSQL when GYRE_TEST_POSTGRES_URL is set (see .ci/postgres.sh).
"""

from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor, wait
from pathlib import Path

import pytest

from app.storage.migrate import alembic_config
from tests.service.server import Server, free_port, running_server, start_server, wait_for_run
from tests.waiting import wait_until

pytestmark = pytest.mark.slow

SIM_SPEED = 20.0
LONG_RUN_REVOLUTIONS = 100_000  # an hour at 20× real time: it outlives the second server
POSTGRES_URL = os.environ.get("GYRE_TEST_POSTGRES_URL")


@pytest.fixture(params=["sqlite", "postgresql"])
def db_url(request, tmp_path: Path) -> str:
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'gyre.db'}"
    if not POSTGRES_URL:
        pytest.skip("GYRE_TEST_POSTGRES_URL is not set: no PostgreSQL server (see .ci/postgres.sh)")
    from alembic import command

    command.downgrade(alembic_config(POSTGRES_URL), "base")
    return POSTGRES_URL


def explore(server: Server, revolutions: int) -> int:
    body = {"schedule": "plan", "plan": f"a1*{revolutions}"}
    response = server.http.post("/api/runs/exploration", json=body)
    assert response.status_code == 201, response.text
    return response.json()["id"]


def second_server_output(db_url: str, tmp_path: Path) -> subprocess.CompletedProcess:
    """`gyre serve` for the same rig on the same database, as a second `make run` would be."""
    env = os.environ | {"GYRE_DB_URL": db_url, "GYRE_TOKEN": "t", "GYRE_SIM_SPEED": "20"}
    env |= {"GYRE_FRONTEND_DIR": str(tmp_path / "none")}
    command = [sys.executable, "-m", "app.cli", "serve", "--port", str(free_port())]
    return subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)


def test_a_second_server_for_a_rig_refuses_to_start_and_the_first_records_on(db_url, tmp_path):
    with running_server(db_url, SIM_SPEED, tmp_path / "first.log") as first:
        run_id = explore(first, LONG_RUN_REVOLUTIONS)
        second = second_server_output(db_url, tmp_path)
        output = second.stdout + second.stderr
        assert second.returncode != 0
        assert "rig 'sim' is driven by another server" in output, output[-2000:]
        assert f"pid {first.process.pid}" in output
        # The second server left the first one's run alone: still running, still recording.
        before = first.http.get(f"/api/runs/{run_id}").json()
        assert before["status"] == "running"
        wait_for_revolutions(first, run_id, before["revolutions_done"] + 5)
        first.http.post("/api/rig/stop")
        run = wait_for_run(first, run_id)
        transitions = first.http.get(f"/api/runs/{run_id}/transitions?limit=10000").json()
    assert (run["status"], run["reason"]) == ("aborted", "stopped")
    assert transitions["total"] == run["revolutions_done"]
    assert [t["index"] for t in transitions["items"]] == list(range(run["revolutions_done"]))


def wait_for_revolutions(server: Server, run_id: int, revolutions: int) -> None:
    wait_until(
        lambda: server.http.get(f"/api/runs/{run_id}").json()["revolutions_done"] >= revolutions,
        what=f"run {run_id} to record {revolutions} revolutions",
        timeout_s=120,
        interval_s=0.1,
    )


def test_two_rigs_record_side_by_side_and_each_server_drives_only_its_own(db_url, tmp_path):
    lab = {"GYRE_RIG_NAME": "lab2"}
    with (
        running_server(db_url, SIM_SPEED, tmp_path / "sim.log") as sim,
        running_server(db_url, SIM_SPEED, tmp_path / "lab.log", env=lab) as lab2,
    ):
        names = [server.http.get("/api/rig").json()["rig_name"] for server in (sim, lab2)]
        assert names == ["sim", "lab2"]
        runs = {explore(sim, 60): "sim", explore(lab2, 60): "lab2"}
        for server in (sim, lab2):
            for run_id in runs:
                assert wait_for_run(server, run_id)["status"] == "completed"
        for server in (sim, lab2):
            listed = server.http.get("/api/runs").json()["items"]
            assert {run["id"]: run["rig"] for run in listed} == runs
            assert [r["id"] for r in server.http.get("/api/runs?rig=lab2").json()["items"]] == [
                i for i, rig in runs.items() if rig == "lab2"
            ]
        for run_id, rig in runs.items():
            total = sim.http.get(f"/api/runs/{run_id}/transitions").json()["total"]
            assert total == 60, (rig, total)
        body = {"run_ids": list(runs), "alpha": 1.0, "n_states": 4}
        model = sim.http.post("/api/models", json=body)
        assert model.status_code == 201, model.text
        assert model.json()["rigs"] == ["lab2", "sim"]
        policy = sim.http.post("/api/policies", json={"kind": "constant", "action": "a0"}).json()
        assert policy["rig"] == "sim"
        refused = lab2.http.post(f"/api/policies/{policy['id']}/activate")
        assert refused.status_code == 409 and "belongs to rig 'sim'" in refused.json()["detail"]
        assert sim.http.post(f"/api/policies/{policy['id']}/activate").status_code == 200


def test_two_servers_starting_together_on_a_fresh_database_migrate_once(db_url, tmp_path):
    """Both upgrade the new database at the same moment; the migration lock lets one do it."""
    rigs = ({"GYRE_RIG_NAME": "sim"}, {"GYRE_RIG_NAME": "lab2"})
    with ThreadPoolExecutor(2) as pool:
        starting = [
            pool.submit(
                start_server, db_url, SIM_SPEED, tmp_path / f"{env['GYRE_RIG_NAME']}.log", env
            )
            for env in rigs
        ]
        wait(starting)
    servers = [future.result() for future in starting if future.exception() is None]
    try:
        assert len(servers) == 2, [str(future.exception()) for future in starting]
        runs = {
            explore(server, 20): name for server, name in zip(servers, ("sim", "lab2"), strict=True)
        }
        for run_id in runs:
            assert wait_for_run(servers[0], run_id)["revolutions_done"] == 20
        listed = servers[1].http.get("/api/runs").json()["items"]
        assert {run["id"]: run["rig"] for run in listed} == runs
    finally:
        for server in servers:
            server.http.close()
            server.process.terminate()
            server.process.wait(timeout=30)
