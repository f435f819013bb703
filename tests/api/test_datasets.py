"""Datasets that travel: export runs, import them anywhere, and fit the identical model."""

from __future__ import annotations

import hashlib
import io
import json
import math
import sqlite3
import zipfile
from datetime import timedelta
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select
from typer.testing import CliRunner

from app.cli import cli
from app.learning import fit_model
from app.storage import queries
from app.storage.datasets import export_dataset
from app.storage.db import make_engine, make_session_factory
from app.storage.models import Run, utc_now
from tests.api.utils import explore


@pytest.fixture
def exported(client: TestClient, tmp_path: Path) -> tuple[list[int], Path]:
    run_ids = [explore(client, plan)["id"] for plan in ("a1*12,a0*10", "a1*6,a0*6,a1*6")]
    with client.app.state.session_factory() as session:
        export_dataset(session, run_ids, tmp_path / "dataset")
    return run_ids, tmp_path / "dataset"


def import_into(db_url: str, directory: Path):
    return CliRunner().invoke(cli, ["import", str(directory), "--db", db_url])


def fitted(session_factory, run_ids: list[int]) -> dict:
    with session_factory() as session:
        transitions = queries.transition_set(session, run_ids)
    return fit_model(transitions, 1.0, n_states=4, seeds=(0, 1)).to_dict()


def run_count(db_url: str) -> int:
    with make_session_factory(make_engine(db_url))() as session:
        return session.scalar(select(func.count()).select_from(Run))


def test_a_round_trip_through_a_fresh_database_fits_the_identical_model(
    client: TestClient, exported, tmp_path: Path
) -> None:
    run_ids, directory = exported
    manifest = json.loads((directory / "manifest.json").read_text())
    assert manifest["format"] == "gyre-dataset" and manifest["rigs"] == ["sim"]
    assert pq.read_table(directory / "transitions.parquet").num_rows == 22 + 18
    assert manifest["files"]["frames"]["rows"] == 8 * 40
    fresh = f"sqlite:///{tmp_path / 'fresh.db'}"
    result = import_into(fresh, directory)
    assert result.exit_code == 0, result.output
    imported = make_session_factory(make_engine(fresh))
    with imported() as session:
        runs = session.scalars(select(Run).order_by(Run.id)).all()
        assert [run.revolutions_done for run in runs] == [22, 18]
        assert runs[0].provenance["imported_from"]["run_id"] == run_ids[0]
        assert runs[0].provenance["rig_name"] == "sim"  # the original provenance is kept
        new_ids = [run.id for run in runs]
    assert fitted(imported, new_ids) == fitted(client.app.state.session_factory, run_ids)


def test_importing_the_same_dataset_twice_is_refused_and_adds_nothing(exported, tmp_path):
    _, directory = exported
    fresh = f"sqlite:///{tmp_path / 'fresh.db'}"
    assert import_into(fresh, directory).exit_code == 0
    again = import_into(fresh, directory)
    assert again.exit_code == 1 and "already imported as runs [1, 2]" in again.output
    assert run_count(fresh) == 2


def test_a_corrupt_or_foreign_dataset_is_named_and_nothing_is_imported(exported, tmp_path):
    _, directory = exported
    fresh = f"sqlite:///{tmp_path / 'fresh.db'}"
    frames = directory / "frames.parquet"
    data = bytearray(frames.read_bytes())
    data[len(data) // 2] ^= 0xFF
    frames.write_bytes(bytes(data))
    corrupt = import_into(fresh, directory)
    assert corrupt.exit_code == 1 and "frames.parquet is corrupt" in corrupt.output
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "manifest.json").write_text(json.dumps({"format": "lerobot"}))
    refused = import_into(fresh, foreign)
    assert refused.exit_code == 1 and "not a Gyre dataset" in refused.output
    assert run_count(fresh) == 0


def test_a_non_finite_feature_is_imported_as_not_measured(exported, tmp_path):
    """A dataset from elsewhere may hold NaN where Gyre stores null: the fit reads it as NaN."""
    _, directory = exported
    path = directory / "transitions.parquet"
    rows = pq.read_table(path).to_pylist()
    rows[3]["start_features"][0] = math.nan  # a revolution not measured
    rows[3]["valid"] = False
    pq.write_table(pa.Table.from_pylist(rows, schema=pq.read_schema(path)), path)
    manifest = json.loads((directory / "manifest.json").read_text())
    manifest["files"]["transitions"]["sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
    (directory / "manifest.json").write_text(json.dumps(manifest))
    fresh = f"sqlite:///{tmp_path / 'fresh.db'}"
    result = import_into(fresh, directory)
    assert result.exit_code == 0, result.output
    with make_session_factory(make_engine(fresh))() as session:
        transitions = queries.transition_set(session, [1, 2])
    assert math.isnan(transitions.start[3, 0])
    assert np.isfinite(np.delete(transitions.start[:, 0], 3)).all()


def test_the_api_downloads_a_dataset_that_gyre_imports(client: TestClient, tmp_path: Path) -> None:
    run_id = explore(client, "a1*5")["id"]
    response = client.get(f"/api/datasets?run_ids={run_id}")
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "application/zip"
    with zipfile.ZipFile(io.BytesIO(response.content)) as archive:
        archive.extractall(tmp_path)
    fresh = f"sqlite:///{tmp_path / 'fresh.db'}"
    assert import_into(fresh, tmp_path / "gyre-dataset").exit_code == 0
    assert run_count(fresh) == 1
    assert client.get("/api/datasets?run_ids=999").status_code == 404
    assert client.get("/api/datasets?run_ids=1,x").status_code == 422


def test_prune_drops_old_runs_frames_and_keeps_their_transitions(client: TestClient) -> None:
    old, recent = (explore(client, "a1*4")["id"] for _ in range(2))
    factory = client.app.state.session_factory
    with factory.begin() as session:
        session.get(Run, old).ended_at = utc_now() - timedelta(days=40)
    url = client.app.state.settings.db_url
    result = CliRunner().invoke(cli, ["prune", "--frames-older-than", "30", "--db", url])
    assert result.exit_code == 0, result.output
    assert "deleted 32 frames of 1 runs" in result.output
    frames = {r: client.get(f"/api/runs/{r}/frames").json()["total"] for r in (old, recent)}
    assert frames == {old: 0, recent: 32}
    assert client.get(f"/api/runs/{old}/transitions").json()["total"] == 4


def test_the_database_grows_by_at_most_1_5_mb_per_1000_revolutions(client: TestClient) -> None:
    path = Path(client.app.state.settings.db_url.removeprefix("sqlite:///"))
    before = checkpointed_bytes(path)
    explore(client, "a1*100,a0*100")
    per_1000 = (checkpointed_bytes(path) - before) * 1000 / 200
    assert per_1000 <= 1.5e6, per_1000


def checkpointed_bytes(path: Path) -> int:
    with sqlite3.connect(path) as connection:
        connection.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    return path.stat().st_size
