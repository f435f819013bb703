"""The recording path has connections of its own: requests holding every pooled connection of
the server (fits, a burst of reads) neither delay nor fail a recording."""

from __future__ import annotations

from pathlib import Path

import pytest
from sqlalchemy import func, select

from app.config import Settings
from app.main import create_app
from app.storage.db import make_engine
from app.storage.models import Run, TransitionRow
from tests.api.utils import TEST_ACCESS, operator_client
from tests.waiting import wait_until

pytestmark = pytest.mark.timeout(120)


def test_a_starved_request_pool_does_not_delay_or_fail_a_recording(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'gyre.db'}"
    settings = Settings(
        db_url=url,
        sim_speed=200.0,
        fit_warm_up=False,
        frontend_dir=tmp_path / "no-frontend",
        **TEST_ACCESS,
    )
    with operator_client(create_app(settings)) as client:
        plan = {"schedule": "plan", "plan": "a1*40,a0*20"}
        run_id = client.post("/api/runs/exploration", json=plan).json()["id"]
        requests = client.app.state.session_factory.kw["bind"].pool
        held = [requests.connect() for _ in range(requests.size() + requests._max_overflow)]
        assert requests.checkedin() == 0 and requests.overflow() == requests._max_overflow
        observer = make_engine(url)  # the test's own view of the database
        try:
            with observer.connect() as connection:

                def stored() -> tuple[str, int]:
                    status = connection.scalar(select(Run.status).where(Run.id == run_id))
                    count = select(func.count()).where(TransitionRow.run_id == run_id)
                    connection.rollback()  # a fresh snapshot at the next look
                    return status, connection.scalar(count)

                status, transitions = wait_until(
                    stored,
                    lambda s: s[0] != "running",
                    "the run to be recorded to its end",
                    timeout_s=60,
                )
            rig = client.get("/api/rig").json()  # no database: it answers while starved
        finally:
            for connection in held:
                connection.close()
            observer.dispose()
        assert (status, transitions) == ("completed", 60)
        assert rig["mode"] == "idle" and rig["estop_reason"] is None
        assert rig["stats"]["recorder_failures"] == 0 and rig["stats"]["recorder_spill"] is None
