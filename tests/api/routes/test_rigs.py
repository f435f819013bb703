"""GET /api/rigs and the rig filters: every rig's data is listed; this server's rig is marked."""

from __future__ import annotations

import os
from datetime import timedelta

from fastapi.testclient import TestClient

from app.storage.models import ModelRow, RigLease, Run, utc_now
from tests.api.utils import explore


def seed_other_rig(client: TestClient, lease_age_s: float) -> int:
    """A completed run of rig lab2, whose server renewed its lease `lease_age_s` ago."""
    renewed = utc_now() - timedelta(seconds=lease_age_s)
    with client.app.state.session_factory.begin() as session:
        run = Run(rig="lab2", kind="exploration", status="completed", params={})
        session.add(run)
        session.add(
            RigLease(
                rig="lab2",
                holder="other",
                host="lab-pc",
                pid=4242,
                since=renewed - timedelta(hours=1),
                renewed_at=renewed,
                expires_at=renewed + timedelta(seconds=15),
            )
        )
        session.flush()
        return run.id


def test_rigs_name_each_rig_its_runs_and_its_lease_holder(client: TestClient) -> None:
    explore(client, "a1*2")
    seed_other_rig(client, lease_age_s=60)
    lab2, sim = client.get("/api/rigs").json()
    assert (sim["name"], sim["this_server"], sim["runs"]) == ("sim", True, 1)
    assert sim["lease"]["live"] and sim["lease"]["pid"] == os.getpid()
    assert (lab2["name"], lab2["this_server"], lab2["runs"]) == ("lab2", False, 1)
    assert (lab2["lease"]["host"], lab2["lease"]["pid"]) == ("lab-pc", 4242)
    assert not lab2["lease"]["live"]  # renewed a minute ago: its server is gone


def test_runs_and_models_filter_by_rig(client: TestClient) -> None:
    own = explore(client, "a1*4,a0*4")["id"]
    other = seed_other_rig(client, lease_age_s=0)
    assert [run["id"] for run in client.get("/api/runs?rig=lab2").json()["items"]] == [other]
    assert [run["id"] for run in client.get("/api/runs?rig=sim").json()["items"]] == [own]
    fitted = client.post("/api/models", json={"run_ids": [own], "alpha": 1.0, "n_states": 2})
    assert fitted.status_code == 201, fitted.text
    with client.app.state.session_factory.begin() as session:
        pooled = session.get(ModelRow, fitted.json()["id"])
        session.add(ModelRow(**pooled_copy(pooled), rigs=["lab2", "sim"]))
    by_rig = {
        rig: [m["rigs"] for m in client.get(f"/api/models?rig={rig}").json()["items"]]
        for rig in ("sim", "lab2", "lab")
    }
    assert by_rig == {"sim": [["lab2", "sim"], ["sim"]], "lab2": [["lab2", "sim"]], "lab": []}


def pooled_copy(row: ModelRow) -> dict:
    """The columns of a stored model but its id and rigs."""
    skip = {"id", "rigs", "created_at"}
    return {c.key: getattr(row, c.key) for c in ModelRow.__table__.columns if c.key not in skip}
