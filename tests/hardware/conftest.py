"""Emulated devices for the hardware tests: a servo controller on a pty, a video of the sim rig."""

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pytest

from app.control.programs import ScheduleProgram
from app.rig.config import LOOP_PERIOD_S
from app.rig.simulate import sim_session
from hardware.interfaces import Camera, Frame
from tests.hardware.servo_emulator import ServoEmulator

# a1 then a0: the ball climbs to its orbit and falls back, so the replay shows every height.
FILMED_PLAN = ["a1"] * 40 + ["a0"] * 10
LOSSLESS_FOURCC = "FFV1"  # written and read back bit-exact by this OpenCV's FFmpeg


@pytest.fixture
def emulator(tmp_path: Path) -> Iterator[ServoEmulator]:
    device = ServoEmulator(tmp_path / "ttyGYRE")
    yield device
    device.unplug()


class FilmingCamera(Camera):
    """Passes another camera's frames through, keeping a copy of every image."""

    def __init__(self, camera: Camera) -> None:
        self.camera = camera
        self.images: list[np.ndarray] = []

    def read_latest(self) -> Frame:
        frame = self.camera.read_latest()
        self.images.append(frame.image.copy())
        return frame


@dataclass(frozen=True)
class SimVideo:
    """A video file of the simulated camera and the frames it was written from."""

    path: Path
    images: list[np.ndarray]
    fps: float


@pytest.fixture(scope="session")
def sim_video(tmp_path_factory: pytest.TempPathFactory) -> SimVideo:
    """The simulated camera over an exploration, one frame per loop tick, losslessly encoded."""
    session = sim_session(seed=0)
    filming = FilmingCamera(session.loop.camera)
    session.loop.camera = filming
    session.run(ScheduleProgram(FILMED_PLAN, label="filmed"))
    fps = 1.0 / LOOP_PERIOD_S
    path = tmp_path_factory.mktemp("video") / "sim.mkv"
    rows, columns = filming.images[0].shape[:2]
    writer = cv2.VideoWriter(
        str(path), cv2.VideoWriter_fourcc(*LOSSLESS_FOURCC), fps, (columns, rows)
    )
    assert writer.isOpened(), f"this OpenCV cannot write {LOSSLESS_FOURCC}"
    for image in filming.images:
        writer.write(image)
    writer.release()
    return SimVideo(path, filming.images, fps)
