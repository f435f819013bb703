"""Datasets carry the runs' videos: exported beside the tables with their digests, imported into
another server's video directory and seen again there; a video's path is held inside the
dataset as the tables' are, and a format-1 dataset (before videos) still imports."""

from __future__ import annotations

import hashlib
import io
import shutil
import tempfile
import zipfile
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select
from typer.testing import CliRunner

from app.cli import cli
from app.service.revision import revise_run
from app.storage.db import make_engine, make_session_factory
from app.storage.models import FrameRow, Run, VideoRow
from tests.api.dataset_edits import edit_manifest, read_manifest
from tests.api.test_datasets import one_line_refusal
from tests.api.utils import explore
from tests.video_frames import finished_video

pytestmark = pytest.mark.video  # the test's servers keep their videos


@pytest.fixture
def with_videos(client: TestClient, tmp_path: Path) -> tuple[list[int], Path]:
    """Two runs and one re-visioned from the first (sharing its file), exported by the CLI."""
    run_ids = [explore(client, plan)["id"] for plan in ("a1*6,a0*4", "a1*3")]
    for run_id in run_ids:
        finished_video(client, run_id)
    derived = client.post(f"/api/runs/{run_ids[0]}/revision", json={"thresholds": {}}).json()
    run_ids.append(derived["id"])
    out = tmp_path / "dataset"
    url = client.app.state.settings.db_url
    ids = ",".join(map(str, run_ids))
    result = CliRunner().invoke(cli, ["export", "--runs", ids, "--out", str(out), "--db", url])
    assert result.exit_code == 0, result.output
    assert "3 videos" in result.output
    return run_ids, out


def import_into(tmp_path: Path, directory: Path, name: str = "fresh"):
    db = f"sqlite:///{tmp_path / f'{name}.db'}"
    videos = tmp_path / f"{name}-videos"
    args = ["import", str(directory), "--db", db, "--video-dir", str(videos)]
    return CliRunner().invoke(cli, args), db, videos


def test_videos_travel_with_their_runs_and_are_seen_again_after_import(
    client: TestClient, with_videos, tmp_path: Path
) -> None:
    run_ids, directory = with_videos
    entries = read_manifest(directory)["files"]["videos"]
    assert [entry["run_id"] for entry in entries] == run_ids
    assert entries[0]["path"] == entries[2]["path"] != entries[1]["path"]  # one file, shared
    assert sorted(p.name for p in directory.glob("*.mp4")) == sorted(
        {entry["path"] for entry in entries}
    )
    for entry in entries:
        content = (directory / entry["path"]).read_bytes()
        assert hashlib.sha256(content).hexdigest() == entry["sha256"]
    result, db, videos = import_into(tmp_path, directory)
    assert result.exit_code == 0, result.output
    factory = make_session_factory(make_engine(db))
    with factory() as session:
        imported = session.scalars(select(VideoRow).order_by(VideoRow.run_id)).all()
        assert [video.run_id for video in imported] == [1, 2, 3]
        first = client.get(f"/api/runs/{run_ids[0]}").json()["video"]
        assert imported[0].frames == first["frames"] and imported[0].status == "complete"
        copied = videos / imported[0].path
        assert copied.read_bytes() == (directory / entries[0]["path"]).read_bytes()
        assert copied.is_relative_to(videos / "imported")
        again = revise_run(session, 1, {}, videos)  # its images came along
        frames = session.scalars(select(FrameRow).where(FrameRow.run_id == again.id)).all()
        assert frames and all(frame.ok for frame in frames)
        assert session.get(Run, again.id).provenance["imported_from"]["run_id"] == run_ids[0]


@pytest.mark.parametrize("way", ["parent", "absolute", "link", "subdirectory"])
def test_a_video_path_leading_out_of_the_dataset_is_refused(with_videos, tmp_path, way) -> None:
    _, directory = with_videos
    outside = tmp_path / "outside.mp4"
    shutil.copy(next(directory.glob("*.mp4")), outside)
    path = {
        "parent": "../outside.mp4",
        "absolute": str(outside),
        "link": "link.mp4",
        "subdirectory": "sub/../outside.mp4",
    }[way]
    if way == "link":
        (directory / "link.mp4").symlink_to(outside)

    def point_outside(manifest: dict) -> None:
        manifest["files"]["videos"][1]["path"] = path

    edit_manifest(directory, point_outside)
    result, _, videos = import_into(tmp_path, directory)
    line = one_line_refusal(result)
    assert "files.videos" in line and "path" in line, line
    assert not videos.exists() or not any(videos.rglob("*.mp4"))


def test_a_corrupt_or_foreign_video_is_refused_and_nothing_imported(with_videos, tmp_path):
    _, directory = with_videos
    video = directory / read_manifest(directory)["files"]["videos"][1]["path"]
    video.write_bytes(video.read_bytes()[:-10])
    result, db, videos = import_into(tmp_path, directory, "corrupt")
    assert "is corrupt: its SHA-256 differs" in one_line_refusal(result)
    video.write_bytes(b"#!/bin/sh\necho not a video\n")

    def match(manifest: dict) -> None:
        for entry in manifest["files"]["videos"]:
            if entry["path"] == video.name:
                entry["sha256"] = hashlib.sha256(video.read_bytes()).hexdigest()

    edit_manifest(directory, match)
    result, db, videos = import_into(tmp_path, directory, "foreign")
    assert "not a Gyre video" in one_line_refusal(result)
    with make_session_factory(make_engine(db))() as session:
        assert session.scalars(select(Run)).all() == []
    assert not videos.exists() or not any(videos.rglob("*.mp4"))


def test_a_format_1_dataset_from_before_videos_still_imports(with_videos, tmp_path) -> None:
    _, directory = with_videos
    frames = directory / "frames.parquet"
    pq.write_table(pq.read_table(frames).drop_columns(["video_pts"]), frames)

    def as_format_1(manifest: dict) -> None:
        manifest["format_version"] = 1
        del manifest["files"]["videos"]
        manifest["files"]["frames"]["sha256"] = hashlib.sha256(frames.read_bytes()).hexdigest()

    edit_manifest(directory, as_format_1)
    result, db, _ = import_into(tmp_path, directory)
    assert result.exit_code == 0, result.output
    with make_session_factory(make_engine(db))() as session:
        assert {f.video_pts for f in session.scalars(select(FrameRow))} == {None}
        assert session.scalars(select(VideoRow)).all() == []
    table = pq.read_table(directory / "frames.parquet")
    assert "video_pts" not in table.schema.names and isinstance(table, pa.Table)


def test_the_api_sends_the_dataset_with_its_videos_from_a_file_it_then_removes(
    client: TestClient, with_videos, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run_ids, exported = with_videos
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    response = client.get("/api/datasets", params={"run_ids": ",".join(map(str, run_ids))})
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "application/zip"
    assert 'filename="runs_1_2_3.zip"' in response.headers["content-disposition"]
    with zipfile.ZipFile(io.BytesIO(response.content)) as archive:
        archive.extractall(tmp_path / "downloaded")
    downloaded = tmp_path / "downloaded" / "gyre-dataset"
    for video in read_manifest(exported)["files"]["videos"]:
        assert (downloaded / video["path"]).read_bytes() == (exported / video["path"]).read_bytes()
    result, _, videos = import_into(tmp_path, downloaded)
    assert result.exit_code == 0, result.output
    assert len(list(videos.rglob("*.mp4"))) == 2  # the re-visioned run shares its source's
    assert list(scratch.iterdir()) == []
    assert client.get("/api/datasets?run_ids=999").status_code == 404
    assert list(scratch.iterdir()) == []
