"""Provenance: every run and model says what produced it, so a result can be traced back."""

from __future__ import annotations

from fastapi.testclient import TestClient

from app.storage.provenance import code_version
from hardware.sim.params import SimParams
from tests.api.utils import explore


def test_a_run_records_its_rig_thresholds_loop_actions_simulator_and_code(
    client: TestClient,
) -> None:
    thresholds = client.get("/api/vision/thresholds").json()
    changed = thresholds | {"min_brightness": thresholds["min_brightness"] - 10}
    assert client.put("/api/vision/thresholds", json=changed).status_code == 200
    run = explore(client, "a1*2")
    provenance = client.get(f"/api/runs/{run['id']}").json()["provenance"]
    assert provenance["rig_name"] == "sim" and provenance["rig_file"]["kind"] == "sim"
    assert provenance["thresholds"] == changed  # the thresholds in force, not the file's
    assert provenance["loop_period_s"] == 0.09
    assert provenance["actions"]["a1"]["amplitudes_notches"] == [20, 30]
    assert provenance["sim"]["seed"] == provenance["rig_file"]["sim"]["seed"]
    assert provenance["sim"]["params"]["ball_mass_kg"] == SimParams().ball_mass_kg
    assert provenance["gyre"] == code_version()
    assert provenance["gyre"]["version"]


def test_a_model_records_the_code_and_a_digest_of_exactly_what_it_learned_from(
    client: TestClient,
) -> None:
    runs = [explore(client, "a1*8,a0*8")["id"] for _ in range(2)]
    fits = [
        client.post("/api/models", json={"run_ids": ids, "alpha": 1.0, "n_states": 3}).json()
        for ids in (runs, runs, runs[:1])
    ]
    same, again, fewer = (fit["provenance"] for fit in fits)
    assert same["gyre"] == code_version()
    assert same["inputs"]["run_ids"] == runs and same["inputs"]["alpha"] == 1.0
    assert same["transitions"] == again["transitions"]
    assert fewer["transitions"]["count"] == 16 and same["transitions"]["count"] == 32
    assert fewer["transitions"]["sha256"] != same["transitions"]["sha256"]
