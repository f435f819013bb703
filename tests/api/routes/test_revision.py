"""POST /api/runs/{id}/revision and `gyre revision`: only the operator starts one, bad thresholds
are 422 naming the field, and the derived run names its source and fits like any run."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient
from typer.testing import CliRunner

from app.cli import cli
from app.config import Settings
from app.main import create_app
from tests.api.utils import VIEWER_TOKEN, explore, operator_client, wait_for_end
from tests.video_frames import finished_video

pytestmark = pytest.mark.video  # the test's servers keep their videos


def recorded(client: TestClient, plan: str = "a1*10,a0*6") -> dict:
    run = explore(client, plan)
    return finished_video(client, run["id"])


def test_only_an_authenticated_operator_may_start_a_revision(client: TestClient) -> None:
    run = recorded(client, "a1*3")
    url, body = f"/api/runs/{run['id']}/revision", {"thresholds": {}}
    viewer = client.post(url, json=body, headers={"Authorization": f"Bearer {VIEWER_TOKEN}"})
    assert viewer.status_code == 403
    assert client.post(url, json=body, headers={"Authorization": "Bearer wrong"}).status_code == 401
    assert client.get("/api/runs").json()["total"] == 1  # neither stored a run
    assert client.post(url, json=body).status_code == 201


def test_bad_thresholds_are_422_naming_the_field(client: TestClient) -> None:
    run = recorded(client, "a1*3")
    url = f"/api/runs/{run['id']}/revision"
    for thresholds, field in (
        ({"min_brightness": 300}, "min_brightness"),
        ({"ball_margin": 0}, "ball_margin"),
        ({"min_blob_px": "4"}, "min_blob_px"),
        ({"min_brightnes": 150}, "min_brightnes"),
    ):
        response = client.post(url, json={"thresholds": thresholds})
        assert response.status_code == 422, thresholds
        assert response.json()["detail"][0]["loc"] == ["body", "thresholds", field]
    missing = client.post(url, json={})
    assert missing.status_code == 422 and missing.json()["detail"][0]["loc"][-1] == "thresholds"
    assert client.get("/api/runs").json()["total"] == 1


def test_a_run_not_there_or_without_a_video_is_refused(settings: Settings) -> None:
    off = settings.model_copy(update={"video": False})
    with operator_client(create_app(off)) as client:
        run = explore(client, "a1*2")
        response = client.post(f"/api/runs/{run['id']}/revision", json={"thresholds": {}})
        assert response.status_code == 409 and "has no video" in response.json()["detail"]
        missing = client.post("/api/runs/999/revision", json={"thresholds": {}})
        assert missing.status_code == 404 and "run 999 not found" in missing.json()["detail"]


def test_a_run_still_recording_is_refused(client: TestClient) -> None:
    started = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": "a1*5000"})
    run_id = started.json()["id"]
    response = client.post(f"/api/runs/{run_id}/revision", json={"thresholds": {}})
    assert response.status_code == 409 and "still recording" in response.json()["detail"]
    client.post("/api/rig/stop")
    wait_for_end(client, f"/api/runs/{run_id}")


def test_the_derived_run_names_its_source_and_fits_like_any_run(client: TestClient) -> None:
    run = recorded(client)
    change = {"ball_margin": 20, "min_brightness": 150}
    response = client.post(f"/api/runs/{run['id']}/revision", json={"thresholds": change})
    assert response.status_code == 201, response.text
    derived = response.json()
    revision = derived["provenance"]["revision"]
    assert revision["source_run_id"] == run["id"]
    assert revision["source_thresholds"] == run["provenance"]["thresholds"]
    assert revision["thresholds"] == run["provenance"]["thresholds"] | change
    assert derived["provenance"]["thresholds"] == revision["thresholds"]
    assert (derived["kind"], derived["revolutions_done"]) == ("exploration", 16)
    assert derived["video"]["frames"] == run["video"]["frames"]
    fit = client.post(
        "/api/models", json={"run_ids": [derived["id"]], "alpha": 1.0, "n_states": 3, "seeds": [0]}
    )
    assert fit.status_code in (201, 202), fit.text


def test_gyre_revision_stores_the_derived_run(client: TestClient) -> None:
    run = recorded(client, "a1*4")
    url = client.app.state.settings.db_url
    result = CliRunner().invoke(
        cli, ["revision", str(run["id"]), "--patch-margin", "50", "--db", url]
    )
    assert result.exit_code == 0, result.output
    assert f"run {run['id']} re-visioned as run 2" in result.output
    derived = client.get("/api/runs/2").json()
    assert derived["provenance"]["revision"]["thresholds"]["patch_margin"] == 50
    refused = CliRunner().invoke(cli, ["revision", "99", "--db", url])
    assert refused.exit_code == 1 and "run 99 not found" in refused.output
    out_of_range = CliRunner().invoke(cli, ["revision", "1", "--min-brightness", "256"])
    assert out_of_range.exit_code == 2 and "--min-brightness" in out_of_range.output
