"""A loop that dies under the server: the status says e-stop and why, the run fails, no new
run starts (it said idle with no faults, and took new runs with 201, while nothing ran)."""

from pathlib import Path

import pytest

from app.config import Settings
from app.main import create_app
from tests.api.utils import TEST_ACCESS, operator_client, wait_for_mode, wait_for_run

pytestmark = pytest.mark.timeout(120)
OVERFLOW = "timestamp too large to convert to C _PyTime_t"  # what a period of inf raised


def test_a_loop_whose_clock_fails_is_an_estop_on_the_status_and_its_run_fails(tmp_path: Path):
    settings = Settings(
        db_url=f"sqlite:///{tmp_path / 'gyre.db'}",
        sim_speed=200.0,
        fit_warm_up=False,
        frontend_dir=tmp_path / "no-frontend",
        **TEST_ACCESS,
    )
    with operator_client(create_app(settings)) as client:
        plan = {"schedule": "plan", "plan": "a1*500"}
        run = client.post("/api/runs/exploration", json=plan).json()

        def overflow() -> None:
            raise OverflowError(OVERFLOW)

        client.app.state.rig.loop.clock.wait_next = overflow
        rig = wait_for_mode(client, "estop")
        assert rig["estop_reason"] == f"loop thread ended: OverflowError: {OVERFLOW}"
        assert rig["estop_reason"] in rig["faults"] and rig["run"] is None
        failed = wait_for_run(client, run["id"])
        assert failed["status"] == "failed" and failed["reason"] == rig["estop_reason"]
        refused = client.post("/api/runs/exploration", json=plan)
        assert refused.status_code == 409 and "e-stop" in refused.json()["detail"]
