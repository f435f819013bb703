"""The video encoder: frames land at their pts and read back as the camera saw them; behind, it
drops and counts rather than waits; a video it cannot write ends failed, saying why."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from app.config import Settings
from app.control.programs import ScheduleProgram
from app.rig.simulate import sim_session
from app.storage.video import KEY_FRAME_INTERVAL, VideoWriter, read_video
from app.storage.video_recorder import VideoEnded, VideoRecorder
from tests.waiting import wait_until

PERIOD_S = 0.09
# Their encoders niced, not idle: on cores kept busy an idle one gets no time (tests/conftest.py).
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def images() -> list[np.ndarray]:
    """The simulated camera's frames of the arm swinging the ball, as the loop hands them on."""
    session = sim_session(seed=0)
    session.loop.keep_images = True
    revolutions = session.run(ScheduleProgram(["a1"] * 5))
    return [image for revolution in revolutions for image in revolution.images]


def test_frames_read_back_at_their_pts_as_the_camera_saw_them(tmp_path: Path, images) -> None:
    writer = VideoWriter(tmp_path / "run.mp4", PERIOD_S)
    pts = [0, 1, 2, 5, 6, 7, 20, *range(21, 40)]  # gaps: revolutions the encoder dropped
    for k in pts:
        writer.write(images[k], k)
    stats = writer.close()
    assert (stats.frames, stats.width_px, stats.height_px) == (len(pts), 160, 120)
    decoded = list(read_video(tmp_path / "run.mp4", PERIOD_S))
    assert [k for k, _ in decoded] == pts
    for k, image in decoded:  # H.264 4:4:4 at CRF 14: close, not identical
        error = np.abs(image.astype(int) - images[k].astype(int))
        assert error.mean() < 2.5 and image.shape == images[k].shape


def test_a_frame_not_after_the_last_or_of_another_size_is_refused(tmp_path: Path, images) -> None:
    writer = VideoWriter(tmp_path / "run.mp4", PERIOD_S)
    writer.write(images[0], 3)
    with pytest.raises(ValueError, match="not after"):
        writer.write(images[1], 3)
    with pytest.raises(ValueError, match="80×60 frame in a 160×120 video"):
        writer.write(images[1][::2, ::2].copy(), 4)
    with pytest.raises(FileExistsError):  # never over another file
        VideoWriter(tmp_path / "run.mp4", PERIOD_S)
    writer.close()


class Ends:
    def __init__(self) -> None:
        self.ended: list[VideoEnded] = []

    def __call__(self, ended: VideoEnded) -> None:
        self.ended.append(ended)


def test_behind_it_drops_whole_revolutions_and_counts_them_without_waiting(
    tmp_path: Path, images
) -> None:
    ends = Ends()
    revolution = [(k, images[k]) for k in range(8)]
    budget = 2 * sum(image.nbytes for _, image in revolution)
    # Not started, it is stuck: a put that waited for it would never return.
    recorder = VideoRecorder(tmp_path, ends, max_backlog_bytes=budget, scheduling="nice")
    recorder.open(7, "sim/run-7.mp4", PERIOD_S)
    accepted = [recorder.put(7, [(8 * r + k, image) for k, image in revolution]) for r in range(5)]
    assert accepted == [True, True, False, False, False]
    assert (recorder.dropped_frames, recorder.backlog_frames) == (24, 16)
    recorder.end(7, lead_in_frames=0)
    recorder.start()
    recorder.close()
    [ended] = ends.ended
    assert (ended.status, ended.frames, ended.dropped_frames) == ("complete", 16, 24)
    assert [k for k, _ in read_video(tmp_path / "sim/run-7.mp4", PERIOD_S)] == list(range(16))
    assert recorder.backlog_frames == 0


def test_a_video_that_cannot_be_written_ends_failed_with_the_reason(tmp_path: Path, images) -> None:
    (tmp_path / "sim").mkdir()
    (tmp_path / "sim" / "run-1.mp4").write_bytes(b"someone else's")
    ends = Ends()
    recorder = VideoRecorder(tmp_path, ends, max_backlog_bytes=2**30, scheduling="nice")
    recorder.start()
    recorder.open(1, "sim/run-1.mp4", PERIOD_S)
    recorder.put(1, [(0, images[0])])
    recorder.open(2, "../outside.mp4", PERIOD_S)  # a name leading out of the video directory
    recorder.put(2, [(0, images[0])])
    recorder.end(1, 0)
    recorder.end(2, 0)
    wait_until(lambda: len(ends.ended), lambda n: n == 2, "both videos to end")
    recorder.close()
    assert [(e.status, e.dropped_frames) for e in ends.ended] == [("failed", 1), ("failed", 1)]
    assert "FileExistsError" in ends.ended[0].reason and "not a file inside" in ends.ended[1].reason
    assert (tmp_path / "sim" / "run-1.mp4").read_bytes() == b"someone else's"
    assert not (tmp_path.parent / "outside.mp4").exists() and recorder.failures == 2


def encoding_run_1(
    tmp_path: Path, ends: Ends, images: list[np.ndarray]
) -> tuple[VideoRecorder, int]:
    """A recorder whose encoder has run 1's first revolution, and that encoder's process id."""
    recorder = VideoRecorder(tmp_path, ends, max_backlog_bytes=2**30, scheduling="nice")
    recorder.start()
    recorder.open(1, "sim/run-1.mp4", PERIOD_S)
    recorder.put(1, [(k, images[k]) for k in range(8)])
    return recorder, wait_until(lambda: recorder.encoder_pid, bool, "the encoder process to start")


def test_an_encoder_that_dies_fails_its_videos_and_the_next_run_gets_a_new_one(
    tmp_path: Path, images
) -> None:
    ends = Ends()
    recorder, pid = encoding_run_1(tmp_path, ends, images)
    os.kill(pid, signal.SIGKILL)
    wait_until(lambda: len(ends.ended), lambda n: n == 1, "run 1's video to end")
    recorder.put(1, [(k, images[k]) for k in range(8, 16)])  # its video has ended: not sent
    recorder.end(1, 0)
    recorder.open(2, "sim/run-2.mp4", PERIOD_S)
    recorder.put(2, [(k, images[k]) for k in range(8)])
    recorder.end(2, 0)
    recorder.close()
    assert [(e.run_id, e.status) for e in ends.ended] == [(1, "failed"), (2, "complete")]
    assert ends.ended[0].reason == "the video encoder process ended (exit code -9)"
    assert [k for k, _ in read_video(tmp_path / "sim/run-2.mp4", PERIOD_S)] == list(range(8))
    assert recorder.failures == 1 and recorder.encoder_pid is None


def test_an_encoder_given_no_time_is_killed_at_the_stop_and_its_videos_end_failed(
    tmp_path: Path, images
) -> None:
    """A machine too busy to run the encoder: the stop waits its bound, not for ever."""
    ends = Ends()
    recorder, pid = encoding_run_1(tmp_path, ends, images)
    os.kill(pid, signal.SIGSTOP)  # scheduled no more, as under SCHED_IDLE on busy cores
    for r in range(1, 40):  # more than a pipe holds: the sender waits on a write
        recorder.put(1, [(8 * r + k, images[k % len(images)]) for k in range(8)])
    recorder.end(1, 0)
    recorder.open(2, "sim/run-2.mp4", PERIOD_S)  # queued behind: never reaches an encoder
    recorder.end(2, 0)
    recorder.close(timeout_s=0.5)
    reason = "the video encoder had not finished 0.5 s after the stop"
    assert [(e.run_id, e.status, e.reason) for e in ends.ended] == [
        (1, "failed", reason),
        (2, "failed", reason),
    ]
    assert recorder.failures == 2 and recorder.encoder_pid is None
    assert not (tmp_path / "sim" / "run-2.mp4").exists()


def test_a_run_without_a_frame_leaves_an_empty_video_and_no_file(tmp_path: Path) -> None:
    ends = Ends()
    recorder = VideoRecorder(tmp_path, ends, max_backlog_bytes=2**20, scheduling="nice")
    recorder.start()
    recorder.open(3, "sim/run-3.mp4", PERIOD_S)
    recorder.end(3, 0)
    recorder.close()
    assert [(e.status, e.frames) for e in ends.ended] == [("empty", 0)]
    assert not (tmp_path / "sim" / "run-3.mp4").exists()


WRITE_THEN_HANG = """
import sys, time
import numpy as np
from app.storage.video import VideoWriter
images = np.load(sys.argv[1])
writer = VideoWriter(__import__("pathlib").Path(sys.argv[2]), 0.09)
for pts, image in enumerate(images):
    writer.write(image, pts)
writer._file.flush()
print("written", flush=True)
time.sleep(600)
"""


def test_a_video_whose_server_was_killed_reads_up_to_its_last_fragment(
    tmp_path: Path, images
) -> None:
    frames = np.stack(images * 5)  # 200 frames: several fragments
    np.save(tmp_path / "images.npy", frames)
    path = tmp_path / "killed.mp4"
    child = subprocess.Popen(
        [sys.executable, "-c", WRITE_THEN_HANG, str(tmp_path / "images.npy"), str(path)],
        stdout=subprocess.PIPE,
        text=True,
        env=os.environ
        | {"PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])},
    )
    try:
        assert child.stdout.readline().strip() == "written"
    finally:
        child.kill()  # as a power cut would: no trailer, no flush of the encoder
        child.wait()
    decoded = [pts for pts, _ in read_video(path, PERIOD_S)]
    # Lost: the fragment being filled, and the frames still in the encoder's look-ahead.
    assert (
        decoded == list(range(len(decoded)))
        and len(decoded) >= len(frames) - 2 * KEY_FRAME_INTERVAL
    )


def test_as_shipped_the_encoder_runs_only_on_time_nothing_else_wants(
    tmp_path: Path, images
) -> None:
    assert Settings().video_encoder == "idle"
    recorder = VideoRecorder(tmp_path, Ends(), max_backlog_bytes=2**20)
    recorder.start()
    recorder.open(1, "sim/run-1.mp4", PERIOD_S)
    pid = wait_until(lambda: recorder.encoder_pid, bool, "the encoder process to start")
    wait_until(lambda: os.sched_getscheduler(pid), lambda p: p == os.SCHED_IDLE, "SCHED_IDLE")
    recorder.close()
    niced = VideoRecorder(tmp_path, Ends(), max_backlog_bytes=2**20, scheduling="nice")
    niced.start()
    niced.open(2, "sim/run-2.mp4", PERIOD_S)
    pid = wait_until(lambda: niced.encoder_pid, bool, "the niced encoder process to start")
    wait_until(lambda: os.getpriority(os.PRIO_PROCESS, pid), lambda n: n == 10, "niceness 10")
    assert os.sched_getscheduler(pid) == os.SCHED_OTHER
    niced.close()


def x264_options(path: Path) -> str:
    """The settings x264 encoded a video with, as it writes them into the stream."""
    data = path.read_bytes()
    start = data.index(b"options: ")
    return data[start : data.index(b"\0", start)].decode()


@pytest.mark.parametrize(
    ("preset", "search"), [("veryfast", "me=hex subme=2"), ("ultrafast", "me=dia subme=0")]
)
def test_the_preset_set_is_the_one_the_encoder_process_encodes_with(
    tmp_path: Path, images, monkeypatch, preset: str, search: str
) -> None:
    if preset != "veryfast":
        monkeypatch.setenv("GYRE_VIDEO_PRESET", preset)
    settings = Settings()
    assert settings.video_preset == preset
    ends = Ends()
    recorder = VideoRecorder(tmp_path, ends, 2**30, "nice", settings.video_preset)
    recorder.start()
    recorder.open(1, "sim/run-1.mp4", PERIOD_S)
    recorder.put(1, [(k, images[k]) for k in range(8)])
    recorder.end(1, 0)
    recorder.close()
    assert [ended.status for ended in ends.ended] == ["complete"]
    assert search in x264_options(tmp_path / "sim/run-1.mp4")


def test_a_preset_x264_lacks_is_refused_naming_the_setting(monkeypatch) -> None:
    monkeypatch.setenv("GYRE_VIDEO_PRESET", "ludicrous")
    with pytest.raises(ValueError, match="video_preset"):
        Settings()
