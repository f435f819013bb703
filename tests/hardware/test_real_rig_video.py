"""A real rig keeps its runs' video too, at its camera's own resolution: the OpenCV camera
replaying a 320 × 240 film of the simulated rig, the servo on an emulator, a wall clock."""

from __future__ import annotations

from pathlib import Path

import cv2
import pytest

from app.config import Settings
from app.main import create_app
from app.vision.detect import detect
from app.vision.thresholds import VisionThresholds
from tests.api.utils import TEST_ACCESS, operator_client, wait_for_run
from tests.hardware.conftest import LOSSLESS_FOURCC, SimVideo
from tests.hardware.servo_emulator import ServoEmulator
from tests.hardware.test_real_rig import PERIOD_S, write_rig_file
from tests.video_frames import H_LOSS_PX, all_items, downloaded_frames, finished_video, is_tie

pytestmark = pytest.mark.video  # the test's servers keep their videos

WIDTH_PX, HEIGHT_PX = 320, 240


@pytest.fixture(scope="module")
def larger_video(sim_video: SimVideo, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The simulated camera's film at twice its size, as a USB camera of 320 × 240 sends it."""
    path = tmp_path_factory.mktemp("camera") / "camera-320x240.mkv"
    fourcc = cv2.VideoWriter_fourcc(*LOSSLESS_FOURCC)
    writer = cv2.VideoWriter(str(path), fourcc, sim_video.fps, (WIDTH_PX, HEIGHT_PX))
    for image in sim_video.images:
        writer.write(cv2.resize(image, (WIDTH_PX, HEIGHT_PX), interpolation=cv2.INTER_NEAREST))
    writer.release()
    return path


def test_a_real_rigs_run_keeps_its_video_at_the_cameras_resolution(
    tmp_path: Path, emulator: ServoEmulator, larger_video: Path
) -> None:
    rig_file = write_rig_file(tmp_path / "rig.toml", "minissc", emulator.link_path, larger_video)
    settings = Settings(
        rig=str(rig_file),
        db_url=f"sqlite:///{tmp_path / 'gyre.db'}",
        frontend_dir=tmp_path / "no-frontend",
        fit_warm_up=False,
        sim_speed=20,  # the simulator's setting: a real rig keeps real time whatever it says
        **TEST_ACCESS,
    )
    with operator_client(create_app(settings)) as client:
        assert client.app.state.rig.frame_interval_s == PERIOD_S
        response = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": "a1*3"})
        run = wait_for_run(client, response.json()["id"])
        assert run["status"] == "completed", run
        video = finished_video(client, run["id"])["video"]
        assert (video["status"], video["width_px"], video["height_px"]) == (
            "complete",
            WIDTH_PX,
            HEIGHT_PX,
        )
        rows = all_items(client, f"/api/runs/{run['id']}/frames")
        images = downloaded_frames(client, run["id"], tmp_path)
        thresholds = VisionThresholds.model_validate(run["provenance"]["thresholds"])
        for row in rows:
            image = images[row["video_pts"]]
            assert image.shape == (HEIGHT_PX, WIDTH_PX, 3)
            seen = detect(image, thresholds)
            assert seen.ok == row["ok"]
            if seen.ok and not is_tie(image, thresholds):
                assert abs(seen.h_px - row["h"]) <= 2 * H_LOSS_PX  # H is twice as many pixels
