"""Every run keeps what the camera saw: a video per run whose frames line up with the run's rows,
served with byte ranges, dropped (and counted) rather than waited for when the encoder is
behind, none with GYRE_VIDEO=off, and gone with its run (or its frames, pruned)."""

from __future__ import annotations

import threading
from datetime import timedelta
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from typer.testing import CliRunner

from app.cli import cli
from app.config import Settings
from app.main import create_app
from app.storage import video_recorder
from app.storage.models import Run, VideoRow, utc_now
from app.vision.detect import detect
from app.vision.thresholds import VisionThresholds
from tests.api.utils import explore, operator_client
from tests.video_frames import H_LOSS_PX, all_items, downloaded_frames, finished_video, is_tie
from tests.waiting import PATIENCE_S

pytestmark = pytest.mark.video  # the test's servers keep their videos

FRAMES_PER_REVOLUTION = 8


def video_file(client: TestClient, run_id: int) -> Path:
    with client.app.state.session_factory() as session:
        name = session.get(VideoRow, run_id).path
    return client.app.state.settings.video_dir / name


def test_an_exploration_keeps_its_video_frame_for_frame(client: TestClient, tmp_path) -> None:
    run = explore(client, "a1*8,a0*4")
    video = finished_video(client, run["id"])["video"]
    lead_in = FRAMES_PER_REVOLUTION * len(run["settle_h_bars"])  # the holds before it
    rows = all_items(client, f"/api/runs/{run['id']}/frames")
    assert len(rows) == 12 * FRAMES_PER_REVOLUTION and lead_in > 0
    assert (video["status"], video["lead_in_frames"], video["dropped_frames"]) == (
        "complete",
        lead_in,
        0,
    )
    assert video["frames"] == lead_in + len(rows)
    assert (video["width_px"], video["height_px"], video["codec"]) == (160, 120, "h264 yuv444p")
    assert [row["video_pts"] for row in rows] == [lead_in + row["index"] for row in rows]
    images = downloaded_frames(client, run["id"], tmp_path)
    assert sorted(images) == list(range(lead_in + len(rows)))
    thresholds = VisionThresholds.model_validate(run["provenance"]["thresholds"])
    ties = 0
    for row in rows:  # each row's image, seen again, is what the loop saw
        image = images[row["video_pts"]]
        seen = detect(image, thresholds)
        assert seen.ok == row["ok"], row
        if is_tie(image, thresholds):
            ties += 1
        elif seen.ok:
            assert abs(seen.h_px - row["h"]) <= H_LOSS_PX, row
    assert ties <= 2


def test_the_video_is_served_in_byte_ranges_for_a_player_to_seek(client: TestClient) -> None:
    run = explore(client, "a1*3")
    finished_video(client, run["id"])
    whole = client.get(f"/api/runs/{run['id']}/video")
    assert whole.headers["content-type"] == "video/mp4"
    assert whole.headers["content-disposition"].startswith("inline")
    part = client.get(f"/api/runs/{run['id']}/video", headers={"Range": "bytes=100-199"})
    assert part.status_code == 206 and part.content == whole.content[100:200]
    assert client.get("/api/runs/999/video").status_code == 404


@pytest.fixture
def settings_without_video(settings: Settings) -> Settings:
    return settings.model_copy(update={"video": False})


def test_with_video_off_runs_keep_their_rows_and_no_video(settings_without_video) -> None:
    with operator_client(create_app(settings_without_video)) as client:
        run = explore(client, "a1*3")
        assert client.get(f"/api/runs/{run['id']}").json()["video"] is None
        rows = all_items(client, f"/api/runs/{run['id']}/frames")
        assert len(rows) == 24 and {row["video_pts"] for row in rows} == {None}
        stats = client.get("/api/rig").json()["stats"]
        assert stats["video_dropped_frames"] is None and stats["video_backlog_frames"] is None
        response = client.get(f"/api/runs/{run['id']}/video")
        assert response.status_code == 404 and "GYRE_VIDEO=off" in response.json()["detail"]
    assert not any(settings_without_video.video_dir.rglob("*.mp4"))


def test_gyre_video_off_in_the_environment_switches_it_off(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("GYRE_VIDEO", "off")
    assert Settings(data_dir=tmp_path).video is False
    monkeypatch.delenv("GYRE_VIDEO")
    assert Settings(data_dir=tmp_path).video is True  # on by default


def test_an_encoder_behind_drops_revolutions_counts_them_and_the_run_goes_on(
    settings: Settings,
) -> None:
    one_revolution_mb = FRAMES_PER_REVOLUTION * 160 * 120 * 3 / 2**20
    behind = settings.model_copy(update={"video_max_backlog_mb": 0.5 * one_revolution_mb})
    with operator_client(create_app(behind)) as client:
        run = explore(client, "a1*4")
        assert run["status"] == "completed" and run["revolutions_done"] == 4
        video = finished_video(client, run["id"])["video"]
        held = FRAMES_PER_REVOLUTION * len(run["settle_h_bars"])
        assert (video["status"], video["frames"]) == ("empty", 0)
        assert video["dropped_frames"] == held + 4 * FRAMES_PER_REVOLUTION
        stats = client.get("/api/rig").json()["stats"]
        assert stats["video_dropped_frames"] >= video["dropped_frames"]
        rows = all_items(client, f"/api/runs/{run['id']}/frames")
        assert {row["video_pts"] for row in rows} == {None}  # no row claims an image


def test_deleting_a_run_removes_its_video_once_no_revision_shares_it(client: TestClient) -> None:
    run = explore(client, "a1*3")
    finished_video(client, run["id"])
    path = video_file(client, run["id"])
    derived = client.post(f"/api/runs/{run['id']}/revision", json={"thresholds": {}}).json()
    assert client.delete(f"/api/runs/{run['id']}").status_code == 204
    assert path.is_file()  # the re-visioned run still shows it
    assert client.get(f"/api/runs/{derived['id']}/video").status_code == 200
    assert client.delete(f"/api/runs/{derived['id']}").status_code == 204
    assert not path.exists()


def test_prune_removes_old_runs_videos_and_keeps_recent_ones(client: TestClient) -> None:
    old, recent = (explore(client, "a1*2")["id"] for _ in range(2))
    for run_id in (old, recent):
        finished_video(client, run_id)
    old_path, recent_path = video_file(client, old), video_file(client, recent)
    with client.app.state.session_factory.begin() as session:
        session.get(Run, old).ended_at = utc_now() - timedelta(days=40)
    url = client.app.state.settings.db_url
    result = CliRunner().invoke(cli, ["prune", "--frames-older-than", "30", "--db", url])
    assert result.exit_code == 0, result.output
    assert "and 1 videos" in result.output
    assert not old_path.exists() and recent_path.is_file()
    assert client.get(f"/api/runs/{old}").json()["video"] is None
    assert client.get(f"/api/runs/{recent}").json()["video"]["status"] == "complete"


def test_a_run_whose_video_is_still_being_written_keeps_it_until_it_is(
    client: TestClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Deleted or pruned then, its file would be made after the row naming it was gone."""
    encoder_free = threading.Event()
    send = video_recorder._Encoder.send

    def behind(encoder, item, images=()) -> None:  # an encoder on a machine kept busy
        encoder_free.wait(PATIENCE_S)
        send(encoder, item, images)

    monkeypatch.setattr(video_recorder._Encoder, "send", behind)
    run_id = explore(client, "a1*2")["id"]
    path = video_file(client, run_id)
    with client.app.state.session_factory.begin() as session:
        session.get(Run, run_id).ended_at = utc_now() - timedelta(days=40)
    refused = client.delete(f"/api/runs/{run_id}")
    assert refused.status_code == 409 and "still being written" in refused.json()["detail"]
    url = client.app.state.settings.db_url
    pruned = CliRunner().invoke(cli, ["prune", "--frames-older-than", "30", "--db", url])
    assert pruned.exit_code == 0 and "0 runs" in pruned.output, pruned.output
    assert client.get(f"/api/runs/{run_id}/frames").json()["total"] == 16
    encoder_free.set()
    finished_video(client, run_id)
    assert client.delete(f"/api/runs/{run_id}").status_code == 204
    assert not path.exists()


# The README's bound on the video's growth: 7 kB a frame of the simulated 160 × 120 camera, 280 MB
# an hour of rig time (benchmarks/db_growth.py measures it: about 200 MB when this was written).
MAX_VIDEO_BYTES_PER_FRAME = 7_000


def test_a_runs_video_grows_within_the_readmes_bound(client: TestClient) -> None:
    run = explore(client, "a1*20,a0*10")
    video = finished_video(client, run["id"])["video"]
    assert video["frames"] >= 30 * FRAMES_PER_REVOLUTION
    assert video["bytes"] / video["frames"] <= MAX_VIDEO_BYTES_PER_FRAME
    assert video["bytes"] == video_file(client, run["id"]).stat().st_size
