"""OpenCVCamera replaying videos: order, size, disc position, timeouts, end of file, detections."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from app.vision.detect import detect
from app.vision.thresholds import VisionThresholds
from hardware.camera import OpenCVCamera, OpenCVCameraConfig
from hardware.interfaces import DriverFault
from tests.hardware.conftest import SimVideo
from tests.waiting import wait_until

WIDTH_PX, HEIGHT_PX, FRAME_COUNT = 320, 240, 12
DISC_RADIUS_PX = 14


def disc_centre_px(index: int) -> tuple[int, int]:
    return 40 + 20 * index, 60 + 10 * index


def write_video(path: Path, fps: float, frame_count: int = FRAME_COUNT) -> Path:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (WIDTH_PX, HEIGHT_PX))
    assert writer.isOpened()
    for index in range(frame_count):
        image = np.full((HEIGHT_PX, WIDTH_PX, 3), 40, np.uint8)
        cv2.circle(image, disc_centre_px(index), DISC_RADIUS_PX, (0, 0, 255), thickness=-1)
        writer.write(image)
    writer.release()
    return path


def red_centroid_px(image: np.ndarray) -> tuple[float, float]:
    blue, green, red = (image[..., c].astype(int) for c in range(3))
    rows, columns = np.nonzero((red > 150) & (green < 100) & (blue < 100))
    return float(columns.mean()), float(rows.mean())


def test_on_demand_replay_returns_every_frame_in_order(tmp_path: Path) -> None:
    video = write_video(tmp_path / "disc.avi", fps=25.0)
    camera = OpenCVCamera(OpenCVCameraConfig(source=str(video), replay="on_demand"))
    assert (camera.width_px, camera.height_px) == (WIDTH_PX, HEIGHT_PX)
    for index in range(FRAME_COUNT):
        frame = camera.read_latest()
        assert frame.index == index
        assert frame.t_s == pytest.approx(index / 25.0)
        assert frame.image.shape == (HEIGHT_PX, WIDTH_PX, 3)
        x_px, y_px = red_centroid_px(frame.image)
        expected_x_px, expected_y_px = disc_centre_px(index)
        assert abs(x_px - expected_x_px) <= 2 and abs(y_px - expected_y_px) <= 2
    with pytest.raises(DriverFault, match="end of video file"):
        camera.read_latest()
    camera.reconnect()
    assert camera.read_latest().index == 0
    camera.close()


def camera_threads() -> list[threading.Thread]:
    return [thread for thread in threading.enumerate() if thread.name.startswith("camera-")]


def test_realtime_replay_keeps_only_the_newest_frame(tmp_path: Path) -> None:
    video = write_video(tmp_path / "fast.avi", fps=200.0)
    camera = OpenCVCamera(OpenCVCameraConfig(source=str(video)))
    wait_until(lambda: not camera_threads(), what="the replay to reach the end of the file")
    read_s = time.monotonic()
    frame = camera.read_latest()
    assert frame.index == FRAME_COUNT - 1
    assert camera.dropped_frames == FRAME_COUNT - 1
    # Its age counts from its capture, before the read: no time bound, only the clock's order.
    assert frame.t_s < read_s
    assert read_s - frame.t_s < camera.frame_age_s <= time.monotonic() - frame.t_s
    with pytest.raises(DriverFault, match="end of video file"):
        camera.read_latest()
    camera.close()


def test_camera_that_stops_delivering_faults_after_timeout(tmp_path: Path) -> None:
    # A frame every 20 s: the next one cannot come within the test, however loaded the machine.
    video = write_video(tmp_path / "slow.avi", fps=0.05, frame_count=3)
    camera = OpenCVCamera(OpenCVCameraConfig(source=str(video), frame_timeout_s=0.3))
    assert camera.read_latest().index == 0
    started_s = time.monotonic()
    with pytest.raises(DriverFault, match=r"no frame for 0\.3 s"):
        camera.read_latest()
    assert time.monotonic() - started_s >= 0.3  # it waited; load can only make it later
    camera.close()
    assert not camera_threads()


def test_missing_source_faults(tmp_path: Path) -> None:
    with pytest.raises(DriverFault, match="cannot open camera"):
        OpenCVCamera(OpenCVCameraConfig(source=str(tmp_path / "absent.avi")))


def test_replay_of_the_simulated_camera_detects_as_the_original(sim_video: SimVideo) -> None:
    thresholds = VisionThresholds()
    expected = [detect(image, thresholds) for image in sim_video.images]
    heights_px = [d.h_px for d in expected if d.ok]
    assert len(heights_px) > 0.9 * len(expected)
    assert min(heights_px) < 5.0 and max(heights_px) > 20.0  # at rest and on the orbit

    camera = OpenCVCamera(OpenCVCameraConfig(source=str(sim_video.path), replay="on_demand"))
    assert camera.fps == pytest.approx(sim_video.fps, rel=1e-3)  # mkv keeps ms
    for index, original in enumerate(expected):
        frame = camera.read_latest()
        replayed = detect(frame.image, thresholds)
        assert frame.index == index
        assert replayed.ok == original.ok, index
        if original.ok:
            assert abs(replayed.h_px - original.h_px) <= 1.0, index
    with pytest.raises(DriverFault, match="end of video file"):
        camera.read_latest()
    camera.close()
