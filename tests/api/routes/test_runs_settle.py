"""Runs begin at rest: an exploration or evaluation holds until H̄ is in the rest band for two
revolutions; those holds are recorded on the run, never among its transitions."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.control.events import ProgramEnded
from app.control.programs import Mode
from app.rig.config import SettleSection
from tests.api.utils import gate_camera, wait_for_revolutions, wait_for_run
from tests.waiting import PATIENCE_S

REST_H_BAR_PX = SettleSection().rest_h_bar_px
# a1 keeps the ball near 28 px; after 4 revolutions of hold it is still above 9.5 px
FAR_ABOVE_REST_PX = REST_H_BAR_PX + 3.0


def test_an_exploration_straight_after_a_control_run_at_the_top_orbit_starts_at_rest(
    client: TestClient,
) -> None:
    policy = client.post("/api/policies", json={"kind": "constant", "action": "a1"}).json()
    control = client.post("/api/runs/control", json={"policy_id": policy["id"]}).json()
    wait_for_revolutions(client, control["id"], 30)
    loop = client.app.state.rig.loop
    gate = gate_camera(client)
    # At the boundary where the control run ends the loop stops at its next frame, so the
    # exploration is queued while the ball is still high.
    loop.subscribe(
        lambda event: (
            gate.shut()
            if isinstance(event, ProgramEnded) and event.program.mode is Mode.CONTROL
            else None
        )
    )
    client.post("/api/rig/stop")
    assert gate.waiting.wait(PATIENCE_S) and loop.program is None
    run = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": "a1*3,a0*2"})
    gate.open()
    assert run.status_code == 201, run.text
    run = wait_for_run(client, run.json()["id"])

    assert client.get(f"/api/runs/{control['id']}").json()["settle_h_bars"] == []
    settle = run["settle_h_bars"]
    assert settle[0] > FAR_ABOVE_REST_PX  # it began high, where the control run left the ball
    assert 2 <= len(settle) < SettleSection().max_revolutions
    assert all(h <= REST_H_BAR_PX for h in settle[-2:])
    transitions = client.get(f"/api/runs/{run['id']}/transitions").json()["items"]
    assert [t["action"] for t in transitions] == ["a1", "a1", "a1", "a0", "a0"]
    assert (
        [t["index"] for t in transitions] == [0, 1, 2, 3, 4] == list(range(run["revolutions_done"]))
    )
    assert transitions[0]["start_h_bar"] == pytest.approx(settle[-1])
    assert transitions[0]["start_h_bar"] <= REST_H_BAR_PX
    assert run["status"] == "completed" and not run["settling"]


def test_an_evaluation_settles_first_and_shows_it_while_it_does(client: TestClient) -> None:
    policy = client.post("/api/policies", json={"kind": "threshold", "theta": 27.0}).json()
    gate = gate_camera(client)
    gate.shut()  # the loop stands still until the status is read
    assert gate.waiting.wait(PATIENCE_S)
    run = client.post(
        "/api/runs/evaluation", json={"policy_id": policy["id"], "revolutions": 4, "alpha": 1.0}
    ).json()
    assert run["settling"] and client.get("/api/rig").json()["run"]["settling"]
    gate.open()
    run = wait_for_run(client, run["id"])
    assert len(run["settle_h_bars"]) >= 2 and run["revolutions_done"] == 4
    transitions = client.get(f"/api/runs/{run['id']}/transitions").json()["items"]
    assert len(transitions) == 4 and transitions[0]["start_h_bar"] <= REST_H_BAR_PX
