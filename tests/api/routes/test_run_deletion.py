"""DELETE /api/runs/{id}: the operator deletes a run that has ended, with its transitions and
frames; the models fitted on it stay, naming it."""

from __future__ import annotations

from pathlib import Path

from fastapi.testclient import TestClient
from sqlalchemy import func, select
from typer.testing import CliRunner

from app.cli import cli
from app.storage.models import FrameRow, ImportedDataset, TransitionRow
from tests.api.utils import VIEWER_HEADERS, explore, wait_for_mode, wait_for_run


def rows_of(client: TestClient, run_id: int) -> tuple[int, int]:
    with client.app.state.session_factory() as session:
        return tuple(
            session.scalar(select(func.count()).where(table.run_id == run_id))
            for table in (TransitionRow, FrameRow)
        )


def test_a_deleted_run_goes_with_its_rows_and_its_models_stay_naming_it(
    client: TestClient,
) -> None:
    gone, kept = explore(client, "a1*6,a0*4")["id"], explore(client, "a1*5,a0*5")["id"]
    body = {"run_ids": [gone, kept], "alpha": 1, "n_states": 3, "seeds": [0]}
    model = client.post("/api/models", json=body).json()
    policy = client.post("/api/policies", json={"kind": "model", "model_id": model["id"]}).json()
    assert rows_of(client, gone) == (10, 80)
    refused = client.delete(f"/api/runs/{gone}", headers=VIEWER_HEADERS)
    assert refused.status_code == 403 and rows_of(client, gone) == (10, 80)
    response = client.delete(f"/api/runs/{gone}")
    assert response.status_code == 204, response.text
    assert rows_of(client, gone) == (0, 0) and rows_of(client, kept) == (10, 80)
    for path in (f"/api/runs/{gone}", f"/api/runs/{gone}/transitions", f"/api/runs/{gone}/frames"):
        assert client.get(path).status_code == 404
    assert [run["id"] for run in client.get("/api/runs").json()["items"]] == [kept]
    assert client.get(f"/api/models/{model['id']}").json()["run_ids"] == [gone, kept]
    assert client.get("/api/policies").json()["items"][0]["id"] == policy["id"]
    again = client.delete(f"/api/runs/{gone}")
    assert again.status_code == 404 and f"run {gone} not found" in again.json()["detail"]


def test_a_running_run_is_not_deleted(client: TestClient) -> None:
    response = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": "a1*5000"})
    run_id = response.json()["id"]
    wait_for_mode(client, "exploration")
    refused = client.delete(f"/api/runs/{run_id}")
    assert refused.status_code == 409 and "running" in refused.json()["detail"]
    client.post("/api/rig/stop")
    assert wait_for_run(client, run_id)["status"] == "aborted"
    assert client.delete(f"/api/runs/{run_id}").status_code == 204


def test_a_dataset_whose_runs_were_all_deleted_imports_again(
    client: TestClient, tmp_path: Path
) -> None:
    run_id = explore(client, "a1*4")["id"]
    url = client.app.state.settings.db_url
    out = tmp_path / "dataset"
    CliRunner().invoke(cli, ["export", "--runs", str(run_id), "--out", str(out), "--db", url])
    imported = CliRunner().invoke(cli, ["import", str(out), "--db", url])
    assert imported.exit_code == 0, imported.output
    new_id = run_id + 1
    assert "already imported" in CliRunner().invoke(cli, ["import", str(out), "--db", url]).output
    assert client.delete(f"/api/runs/{new_id}").status_code == 204
    with client.app.state.session_factory() as session:
        assert session.scalar(select(func.count()).select_from(ImportedDataset)) == 0
    assert CliRunner().invoke(cli, ["import", str(out), "--db", url]).exit_code == 0
