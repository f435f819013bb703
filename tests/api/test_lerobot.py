"""Runs exported as a LeRobot dataset (`gyre export --format lerobot`, GET /api/datasets with
layout=lerobot) and read back as LeRobot's description of its v3.0 layout says a reader finds
them: info.json's path templates lead to each episode's rows and video, the rows' indices and
timestamps line up with the video's frames, the tasks are found by their index, and the
statistics are the rows'."""

from __future__ import annotations

import errno
import json
import math
import zipfile
from io import BytesIO
from pathlib import Path

import av
import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from fastapi.testclient import TestClient
from typer.testing import CliRunner

from app.cli import cli
from app.storage import lerobot_export
from tests.api.utils import explore, wait_for_run
from tests.video_frames import all_items, downloaded_frames, finished_video

pytestmark = pytest.mark.video  # the test's servers keep their videos

CAMERA = "observation.images.camera"
# LeRobot's own check that a frame's timestamp is where the video has it (tolerance_s).
TOLERANCE_S = 1e-4
DEFAULT_FEATURES = ("timestamp", "frame_index", "episode_index", "index", "task_index")


def export(client: TestClient, run_ids: list[int], out: Path):
    url = client.app.state.settings.db_url
    runs = ",".join(map(str, run_ids))
    args = ["export", "--format", "lerobot", "--runs", runs, "--out", str(out), "--db", url]
    return CliRunner().invoke(cli, args)


def decoded(path: Path) -> list[tuple[float, np.ndarray]]:
    """The video's frames as (time in s, BGR image)."""
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        return [
            (float(frame.pts * stream.time_base), frame.to_ndarray(format="bgr24"))
            for frame in container.decode(stream)
        ]


def lerobot_time(seconds: float) -> np.float32:
    """A time as LeRobot's reader compares them: a torch float32 tensor's value."""
    return np.float32(seconds)


def test_runs_export_as_episodes_that_a_lerobot_reader_finds_frame_for_frame(
    client: TestClient, tmp_path: Path
) -> None:
    runs = [finished_video(client, explore(client, plan)["id"]) for plan in ("a1*6", "a1*3,a0*3")]
    revision = client.post(f"/api/runs/{runs[0]['id']}/revision", json={"thresholds": {}})
    assert revision.status_code == 201, revision.text
    runs.append(wait_for_run(client, revision.json()["id"]))  # it shares the first one's video
    out = tmp_path / "lerobot"
    result = export(client, [run["id"] for run in runs], out)
    assert result.exit_code == 0, result.output
    info = json.loads((out / "meta/info.json").read_text())
    rows_of = {run["id"]: all_items(client, f"/api/runs/{run['id']}/frames") for run in runs}
    every_row = [row for rows in rows_of.values() for row in rows]
    assert info["codebase_version"] == "v3.0"
    assert (info["total_episodes"], info["total_frames"], info["total_tasks"]) == (
        3,
        len(every_row),
        1,
    )
    assert info["fps"] == pytest.approx(1 / 0.09) and info["splits"] == {"train": "0:3"}
    for name in DEFAULT_FEATURES:
        assert info["features"][name]["shape"] == [1], name
    camera = info["features"][CAMERA]
    assert (camera["dtype"], camera["shape"]) == ("video", [120, 160, 3])
    assert (camera["info"]["video.codec"], camera["info"]["video.pix_fmt"]) == ("h264", "yuv444p")
    tasks = pd.read_parquet(out / "meta/tasks.parquet")  # as LeRobot reads it: by its index
    episodes = pq.read_table(out / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert [episode["gyre/run_id"] for episode in episodes] == [run["id"] for run in runs]
    video_files = [episode[f"videos/{CAMERA}/file_index"] for episode in episodes]
    assert video_files == [0, 1, 0]  # the revision's images are its source's: one file
    assert len(list((out / "videos").rglob("*.mp4"))) == 2
    pixels = []  # every frame's image, RGB in [0, 1]
    for number, (episode, run) in enumerate(zip(episodes, runs, strict=True)):
        rows = rows_of[run["id"]]
        where = {
            "chunk_index": episode["data/chunk_index"],
            "file_index": episode["data/file_index"],
        }
        table = pq.read_table(out / info["data_path"].format(**where))
        assert table.schema.field("observation.state").type == pa.list_(pa.float32(), 5)
        frames = table.to_pylist()
        assert episode["episode_index"] == number and episode["length"] == len(rows)
        assert [f["index"] for f in frames] == list(
            range(episode["dataset_from_index"], episode["dataset_to_index"])
        )
        assert [f["frame_index"] for f in frames] == list(range(len(rows)))
        assert {f["episode_index"] for f in frames} == {number}
        assert {tasks.iloc[f["task_index"]].name for f in frames} == set(episode["tasks"])
        for frame, row in zip(frames, rows, strict=True):
            h = frame["observation.state"][0]
            assert math.isnan(h) if row["h"] is None else h == pytest.approx(row["h"], abs=1e-4)
            assert frame["action"] == row["targets"] and frame["detected"] == row["ok"]
            assert frame["camera_time_s"] == row["t"] and frame["revolution"] == row["revolution"]
        video = out / info["video_path"].format(
            video_key=CAMERA,
            chunk_index=episode[f"videos/{CAMERA}/chunk_index"],
            file_index=episode[f"videos/{CAMERA}/file_index"],
        )
        images = decoded(video)
        start = episode[f"videos/{CAMERA}/from_timestamp"]
        assert episode[f"videos/{CAMERA}/to_timestamp"] == pytest.approx(
            frames[-1]["timestamp"] + 1 / info["fps"], abs=TOLERANCE_S
        )
        recorded = downloaded_frames(client, run["id"], tmp_path)  # Gyre's own, by pts
        for frame, row in zip(frames, rows, strict=True):  # the image LeRobot asks for is…
            wanted = lerobot_time(start + frame["timestamp"])
            time_s, image = min(images, key=lambda item: abs(item[0] - wanted))
            assert abs(lerobot_time(time_s) - wanted) <= TOLERANCE_S
            assert np.array_equal(image, recorded[row["video_pts"]]), row  # …the frame's own
            pixels.append(image[..., ::-1].reshape(-1, 3) / 255)
    stats = json.loads((out / "meta/stats.json").read_text())
    state = np.array(
        [
            [
                np.nan if v is None else v
                for v in (r["h"], *(r["ball"] or (None, None)), *(r["patch"] or (None, None)))
            ]
            for r in every_row
        ]
    )
    assert stats["observation.state"]["mean"] == pytest.approx(np.nanmean(state, axis=0), abs=1e-3)
    assert stats["observation.state"]["min"] == pytest.approx(np.nanmin(state, axis=0), abs=1e-3)
    assert stats["action"]["max"] == np.max([r["targets"] for r in every_row], axis=0).tolist()
    for name, feature in stats.items():  # one count, the frames', as LeRobot's
        assert feature["count"] == [len(every_row)], name
    assert stats["index"]["max"] == [info["total_frames"] - 1]
    every_pixel = np.vstack(pixels)
    camera = {key: np.array(value) for key, value in stats[CAMERA].items()}
    assert camera["mean"].shape == (3, 1, 1)
    assert camera["mean"].ravel() == pytest.approx(every_pixel.mean(axis=0), abs=1e-6)
    assert camera["std"].ravel() == pytest.approx(every_pixel.std(axis=0), abs=1e-6)
    assert camera["min"].ravel() == pytest.approx(every_pixel.min(axis=0), abs=1e-6)
    assert camera["max"].ravel() == pytest.approx(every_pixel.max(axis=0), abs=1e-6)


def test_a_run_without_its_video_is_refused_naming_it_and_a_failed_export_leaves_nothing(
    client: TestClient, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = finished_video(client, explore(client, "a1*2")["id"])
    other = finished_video(client, explore(client, "a1*2")["id"])
    out = tmp_path / "lerobot"
    missing = export(client, [run["id"], 999], out)
    assert missing.exit_code == 1 and "runs [999] not found" in missing.output
    assert not out.exists()

    def disk_full(*_: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    with monkeypatch.context() as patch:  # the first episode's rows are written, its video not
        patch.setattr(lerobot_export, "copy_file", disk_full)
        failed = export(client, [run["id"], other["id"]], out)
    assert failed.exit_code == 1 and failed.exception.__class__ is SystemExit, failed.output
    assert f"cannot write into {out}: No space left on device" in failed.output
    assert list(out.iterdir()) == []
    assert export(client, [run["id"], other["id"]], out).exit_code == 0
    again = export(client, [run["id"]], out)
    assert again.exit_code == 1 and "is not empty" in again.output

    video_dir = client.app.state.settings.video_dir
    for file in video_dir.rglob("*.mp4"):
        file.write_bytes(file.read_bytes()[:2000])  # cut short: only its header is left
    cut = export(client, [run["id"]], tmp_path / "cut")
    assert cut.exit_code == 1, cut.output
    assert f"run {run['id']}'s video" in cut.output and not any((tmp_path / "cut").iterdir())
    for file in video_dir.rglob("*.mp4"):
        file.unlink()
    gone = export(client, [run["id"]], tmp_path / "without")
    assert gone.exit_code == 1, gone.output
    assert f"run {run['id']}'s video" in gone.output and "every frame's image" in gone.output
    assert not (tmp_path / "without").exists()


def test_the_api_sends_runs_in_lerobots_layout_zipped_and_refuses_a_run_without_its_video(
    client: TestClient,
) -> None:
    run = finished_video(client, explore(client, "a1*2")["id"])
    response = client.get("/api/datasets", params={"run_ids": run["id"], "layout": "lerobot"})
    assert response.status_code == 200, response.text
    with zipfile.ZipFile(BytesIO(response.content)) as dataset:
        info = json.loads(dataset.read("gyre-lerobot/meta/info.json"))
    assert (info["total_episodes"], info["total_frames"]) == (1, 16)
    wrong = client.get("/api/datasets", params={"run_ids": run["id"], "layout": "rosbag"})
    assert wrong.status_code == 422 and "layout" in wrong.text
    for file in client.app.state.settings.video_dir.rglob("*.mp4"):
        file.unlink()
    refused = client.get("/api/datasets", params={"run_ids": run["id"], "layout": "lerobot"})
    assert refused.status_code == 409, refused.text
    assert f"run {run['id']}'s video" in refused.json()["detail"]
    assert client.get("/api/datasets", params={"run_ids": run["id"]}).status_code == 200
