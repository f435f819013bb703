"""A revolution the database rejects during a run e-stops the rig, and GET /api/rig names the
spill file that keeps it."""

from __future__ import annotations

from pathlib import Path

import pytest
from sqlalchemy import delete

from app.config import Settings
from app.main import create_app
from app.storage.models import FrameRow, Run, TransitionRow, VideoRow
from app.storage.spill import read_spill
from tests.api.utils import TEST_ACCESS, getter, operator_client, wait_for_revolutions
from tests.waiting import wait_until

pytestmark = pytest.mark.timeout(120)


def test_a_rejected_revolution_estops_and_the_status_names_its_spill_file(tmp_path: Path) -> None:
    settings = Settings(
        db_url=f"sqlite:///{tmp_path / 'gyre.db'}",
        sim_speed=20.0,
        fit_warm_up=False,
        frontend_dir=tmp_path / "no-frontend",
        **TEST_ACCESS,
    )
    with operator_client(create_app(settings)) as client:
        plan = {"schedule": "plan", "plan": "a1*100000"}
        run_id = client.post("/api/runs/exploration", json=plan).json()["id"]
        wait_for_revolutions(client, run_id, 3)
        with client.app.state.session_factory.begin() as session:  # the run is gone under it
            for table in (FrameRow, TransitionRow, VideoRow):
                session.execute(delete(table).where(table.run_id == run_id))
            session.execute(delete(Run).where(Run.id == run_id))
        rig = wait_until(
            getter(client, "/api/rig"), lambda rig: rig["mode"] == "estop", "the e-stop", 30
        )
    spill = tmp_path / "gyre.db-sim.spill.jsonl"
    reason = rig["estop_reason"]
    assert reason.startswith("cannot record: RevolutionRecord rejected: FOREIGN KEY"), reason
    assert reason.endswith(f"kept in {spill}") and rig["stats"]["recorder_spill"] == str(spill)
    kept = read_spill(spill, lambda record: (record["type"], record["run_id"]))
    assert ("revolution", run_id) in kept
