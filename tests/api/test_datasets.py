"""Datasets that travel: export runs, import them anywhere, and fit the identical model."""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import sqlite3
import zipfile
from datetime import datetime, timedelta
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
from tests.api.dataset_edits import edit_manifest, read_rows, rewrite_table
from tests.api.utils import explore
from tests.video_frames import finished_video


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


@pytest.mark.video
def test_prune_drops_old_runs_frames_and_keeps_their_transitions(client: TestClient) -> None:
    old, recent = (explore(client, "a1*4")["id"] for _ in range(2))
    finished_video(client, old)  # an encoder behind on a busy machine has not made its file yet
    factory = client.app.state.session_factory
    with factory.begin() as session:
        session.get(Run, old).ended_at = utc_now() - timedelta(days=40)
    url = client.app.state.settings.db_url
    result = CliRunner().invoke(cli, ["prune", "--frames-older-than", "30", "--db", url])
    assert result.exit_code == 0, result.output
    assert "deleted 32 frames and 1 videos" in result.output and "of 1 runs" in result.output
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


def one_line_refusal(result) -> str:
    """The CLI's refusal: exit code 1, a single line, no traceback."""
    assert result.exit_code == 1, (result.exit_code, result.output, result.exception)
    assert isinstance(result.exception, SystemExit), result.exception
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.output, result.output
    return lines[0]


def set_run_field(field: str, value):
    def change(manifest: dict) -> None:
        manifest["runs"][0][field] = value

    return change


@pytest.mark.parametrize(
    ("field", "value", "named"),
    [
        ("kind", "bogus", "runs.0.kind"),
        ("params", "string", "runs.0.params"),
        ("feature_names", "h_bar", "runs.0.feature_names"),
        ("feature_names", ["h_bar", "h_bar"], "runs.0"),
        ("revolutions_done", math.inf, "runs.0.revolutions_done"),
        ("revolutions_done", 2**63, "runs.0.revolutions_done"),
        ("revolutions_planned", 2**31, "runs.0.revolutions_planned"),  # past an integer column
        ("revolutions_done", 2**31, "runs.0.revolutions_done"),
        ("alpha", math.nan, "runs.0.alpha"),
        ("params", {"plan": math.inf}, "runs.0.params"),
        ("reason", "x" * 201, "runs.0.reason"),
        ("rig", "sim\x00", "runs.0.rig"),  # PostgreSQL keeps no NUL, in text or JSON
        ("reason", "a\x00b", "runs.0.reason"),
        ("params", {"plan": "a1\x00"}, "runs.0.params"),
        ("provenance", {"a\x00": 1}, "runs.0.provenance"),
        ("status", "running", "runs.0.status"),
        ("started_at", "yesterday", "runs.0.started_at"),
    ],
)
def test_a_run_the_api_could_not_answer_with_is_refused_naming_its_field(
    client: TestClient, exported, field, value, named
) -> None:
    _, directory = exported
    edit_manifest(directory, set_run_field(field, value))
    line = one_line_refusal(import_into(client.app.state.settings.db_url, directory))
    assert f"manifest.json: {named}" in line, line
    assert client.get("/api/runs").json()["total"] == 2  # the exported runs only


@pytest.mark.parametrize(
    ("table", "column", "value", "named"),
    [
        ("transitions", "action", "a9", "action"),
        ("transitions", "h_bar", math.inf, "h_bar"),
        ("transitions", "cost", math.nan, "cost"),
        ("transitions", "features", [math.inf, 0.0, 0.0, 0.0, 0.0, 0.0], "features.0"),
        ("transitions", "features", [1.0], "features"),
        ("transitions", "index", 2, "index"),  # row 3 repeats row 2's index
        ("transitions", "index", 2**31, "index"),  # past an integer column (PostgreSQL's)
        ("transitions", "index", 2**53 - 1, "index"),
        ("frames", "revolution", 2**31, "revolution"),
        ("frames", "video_pts", 2**31, "video_pts"),
        ("transitions", "run_id", 99, "run_id"),
        ("frames", "t", -math.inf, "t"),
        ("frames", "target_1", 300, "target_1"),
        ("frames", "ball_y", None, "ball_x and ball_y"),
    ],
)
def test_a_row_the_api_could_not_answer_with_is_refused_naming_file_row_and_field(
    client: TestClient, exported, table, column, value, named
) -> None:
    _, directory = exported
    rows = read_rows(directory, table)
    rows[3][column] = value
    rewrite_table(directory, table, rows)
    line = one_line_refusal(import_into(client.app.state.settings.db_url, directory))
    assert f"{table}.parquet: row 3: {named}" in line, line
    assert client.get("/api/runs").status_code == 200
    assert client.get("/api/runs").json()["total"] == 2


@pytest.mark.parametrize(
    ("written", "instant"),
    [
        (("2026-06-01T12:00:00+05:00", "2026-06-01T13:30:00+05:00"), "2026-06-01T07:00:00Z"),
        (("2026-06-01T08:00:00+01:00", "2026-06-01T09:30:00+01:00"), "2026-06-01T07:00:00Z"),
        # Without an offset, as Gyre exported from SQLite before: UTC.
        (("2026-06-01T07:00:00", "2026-06-01T08:30:00"), "2026-06-01T07:00:00Z"),
    ],
)
def test_a_run_time_with_an_offset_imports_as_the_same_instant(
    client: TestClient, exported, written, instant
) -> None:
    _, directory = exported
    edit_manifest(directory, set_run_field("started_at", written[0]))
    edit_manifest(directory, set_run_field("ended_at", written[1]))
    result = import_into(client.app.state.settings.db_url, directory)
    assert result.exit_code == 0, result.output
    run = client.get("/api/runs/3").json()  # the exported runs are 1 and 2
    assert datetime.fromisoformat(run["started_at"]) == datetime.fromisoformat(instant)
    ended = datetime.fromisoformat(run["ended_at"]) - datetime.fromisoformat(run["started_at"])
    assert ended == timedelta(minutes=90)


def test_a_path_outside_the_dataset_is_refused_alike_whether_or_not_a_file_is_there(
    client: TestClient, exported, tmp_path: Path
) -> None:
    _, directory = exported
    url = client.app.state.settings.db_url
    outside = tmp_path / "private_key"
    outside.write_text("secret")

    def refusal(path: str) -> str:
        edit_manifest(directory, lambda manifest: manifest["files"]["frames"].update(path=path))
        return one_line_refusal(import_into(url, directory)).replace(path, "PATH")

    seen = {
        refusal(path)
        for path in (str(outside), str(tmp_path / "absent"), "../private_key", "../absent")
    }
    (directory / "link").symlink_to(outside)
    (directory / "dangling").symlink_to(tmp_path / "absent")
    (directory / "loop").symlink_to(directory / "loop")
    links = {refusal(name) for name in ("link", "dangling", "loop")}
    assert len(seen) == 1 and "files.frames.path" in seen.pop()
    assert len(links) == 1 and "is not a file inside the dataset" in links.pop()
    (directory / "manifest.json").rename(tmp_path / "manifest.json")
    (directory / "manifest.json").symlink_to(tmp_path / "manifest.json")
    assert "is not a file inside" in one_line_refusal(import_into(url, directory))
    assert client.get("/api/runs").json()["total"] == 2


def test_the_same_content_imports_once_whatever_id_its_manifest_claims(exported, tmp_path):
    _, directory = exported
    fresh = f"sqlite:///{tmp_path / 'fresh.db'}"
    assert import_into(fresh, directory).exit_code == 0
    edit_manifest(directory, lambda manifest: manifest.update(dataset_id="0" * 64))
    edit_manifest(directory, set_run_field("alpha", None))  # as exported: null, not 0
    line = one_line_refusal(import_into(fresh, directory))
    assert "already imported as runs [1, 2]" in line
    assert run_count(fresh) == 2


@pytest.mark.parametrize(
    "text",
    [
        "not json",
        "[1, 2]",
        "[" * 100_000 + "]" * 100_000,
        '{"format": "gyre-dataset", "format_version": 1}',
        '{"format": "gyre-dataset", "format_version": 1, "dataset_id": 5, "runs": "x"}',
        '{"format": "gyre-dataset", "format_version": 2}',
        "huge",
    ],
)
def test_a_malformed_manifest_is_one_line_not_a_traceback(exported, tmp_path, text):
    _, directory = exported
    (directory / "manifest.json").write_text(text)
    if text == "huge":  # sparse: refused by its size before a byte is read
        os.truncate(directory / "manifest.json", 64 * 2**20 + 1)
    fresh = f"sqlite:///{tmp_path / 'fresh.db'}"
    line = one_line_refusal(import_into(fresh, directory))
    assert "manifest.json: " in line and ("more than a manifest holds" in line) == (text == "huge")
    assert run_count(fresh) == 0


def export_to(client: TestClient, run_id: int, out: Path):
    url = client.app.state.settings.db_url
    return CliRunner().invoke(
        cli, ["export", "--runs", str(run_id), "--out", str(out), "--db", url]
    )


def test_export_refuses_a_link_a_file_or_a_directory_with_files_and_overwrites_nothing(
    client: TestClient, tmp_path: Path
) -> None:
    run_id = explore(client, "a1*4")["id"]
    target = tmp_path / "passwd"  # a system file the export must not touch
    target.write_text("root:x:0:0\n")
    linked = tmp_path / "linked"
    linked.mkdir()
    (linked / "manifest.json").symlink_to(target)
    (tmp_path / "link").symlink_to(tmp_path / "elsewhere", target_is_directory=True)
    refusals = {
        out.name: one_line_refusal(export_to(client, run_id, out))
        for out in (target, linked, tmp_path / "link")
    }
    assert "exists and is not a directory" in refusals["passwd"]
    assert "is not empty" in refusals["linked"]
    assert "is a symbolic link" in refusals["link"]
    assert target.read_text() == "root:x:0:0\n"
    assert not (tmp_path / "elsewhere").exists()
    unwritable = one_line_refusal(export_to(client, run_id, Path("/proc/gyre-export")))
    assert "cannot write into /proc/gyre-export" in unwritable
    empty = tmp_path / "empty"
    empty.mkdir()
    assert export_to(client, run_id, empty).exit_code == 0
    assert (empty / "manifest.json").is_file()


SECRET_PROVENANCE = {"rig_file": {"camera": {"source": "rtsp://admin:s3cret@cam/stream"}}}
SECRET_REASON = "camera fault: cannot open camera 'rtsp://admin:s3cret@cam/stream'"


def test_a_camera_password_recorded_before_redaction_is_neither_exported_nor_imported(
    client: TestClient, exported, tmp_path: Path
) -> None:
    factory = client.app.state.session_factory
    with factory.begin() as session:
        old = Run(kind="exploration", status="aborted", params={}, rig="lab")
        old.provenance, old.reason = SECRET_PROVENANCE, SECRET_REASON
        session.add(old)
        session.flush()
        old_id = old.id
    response = client.get(f"/api/datasets?run_ids={old_id}")
    with zipfile.ZipFile(io.BytesIO(response.content)) as archive:
        assert not [name for name in archive.namelist() if b"s3cret" in archive.read(name)]
        assert b"rtsp://admin:***@cam/stream" in archive.read("gyre-dataset/manifest.json")
    _, directory = exported  # a dataset from elsewhere, carrying a password
    edit_manifest(directory, set_run_field("provenance", SECRET_PROVENANCE))
    edit_manifest(directory, set_run_field("reason", SECRET_REASON))
    fresh = f"sqlite:///{tmp_path / 'fresh.db'}"
    assert import_into(fresh, directory).exit_code == 0
    with make_session_factory(make_engine(fresh))() as session:
        run = session.get(Run, 1)
        assert run.provenance["rig_file"]["camera"]["source"] == "rtsp://admin:***@cam/stream"
        assert run.reason == "camera fault: cannot open camera 'rtsp://admin:***@cam/stream'"
