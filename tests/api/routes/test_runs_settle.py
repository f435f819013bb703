"""Runs begin at rest: an exploration or evaluation holds until H̄ is in the rest band for two
revolutions; those holds are recorded on the run, never among its transitions."""

from __future__ import annotations

import time

import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.rig.config import SettleSection
from tests.api.utils import wait_for_revolutions, wait_for_run

pytestmark = pytest.mark.timeout(120)

REST_H_BAR_PX = SettleSection().rest_h_bar_px
# a1 keeps the ball near 28 px; after 4 revolutions of hold it is still above 9.5 px
FAR_ABOVE_REST_PX = REST_H_BAR_PX + 3.0


@pytest.fixture
def settings(settings: Settings) -> Settings:
    """Slow enough (36 ms a revolution) that the exploration begins within a revolution or two
    of the control run's end, while the ball is still high."""
    return settings.model_copy(update={"sim_speed": 20.0})


def test_an_exploration_straight_after_a_control_run_at_the_top_orbit_starts_at_rest(
    client: TestClient,
) -> None:
    policy = client.post("/api/policies", json={"kind": "constant", "action": "a1"}).json()
    control = client.post("/api/runs/control", json={"policy_id": policy["id"]}).json()
    wait_for_revolutions(client, control["id"], 30)
    loop = client.app.state.rig.loop
    client.post("/api/rig/stop")
    while loop.program is not None:  # the control run ends at the next revolution boundary
        time.sleep(0.001)
    run = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": "a1*3,a0*2"})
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
    run = client.post(
        "/api/runs/evaluation", json={"policy_id": policy["id"], "revolutions": 4, "alpha": 1.0}
    ).json()
    assert run["settling"] and client.get("/api/rig").json()["run"]["settling"]
    run = wait_for_run(client, run["id"])
    assert len(run["settle_h_bars"]) >= 2 and run["revolutions_done"] == 4
    transitions = client.get(f"/api/runs/{run['id']}/transitions").json()["items"]
    assert len(transitions) == 4 and transitions[0]["start_h_bar"] <= REST_H_BAR_PX
