"""Which encoder keeps a run's video: PyAV's libx264 (as Gyre writes it) against OpenCV's
VideoWriter, on the simulated camera's frames of an exploration.

For each: the encoding's CPU time per frame (on this thread), the bytes per hour of rig time (a
frame every 90 ms), and what the vision sees in the decoded frames against the originals: frames
whose `ok` flips, the largest H error over frames that are no tie (tests/video_frames.py: no ball
or patch in two halves of one size), and the ties. PyAV also at 640 × 480 (the frames enlarged),
a USB camera's resolution; and PyAV at x264's faster presets (GYRE_VIDEO_PRESET), whose cost
and bytes are what a machine short of CPU time for the video trades. OpenCV's wheel has no
H.264 encoder (`avc1` does not open); it is measured with `mp4v` (MPEG-4 Part 2), which it has.
Run: .venv/bin/python benchmarks/video_codecs.py [--revolutions 100]
"""

from __future__ import annotations

import argparse
import functools
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
from results import record  # a sibling script: run as python benchmarks/video_codecs.py

from app.control.programs import ScheduleProgram
from app.control.schedules import random_schedule
from app.rig.simulate import sim_session
from app.storage.video import VideoWriter, read_video
from app.storage.video_encoder import DEFAULT_PRESET, Preset
from app.vision.detect import detect
from app.vision.thresholds import VisionThresholds

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.video_frames import is_tie

PERIOD_S = 0.09
FRAMES_PER_HOUR = 3600 / PERIOD_S
THRESHOLDS = VisionThresholds()
FASTER_PRESETS: tuple[Preset, ...] = ("ultrafast", "superfast")


def filmed(revolutions: int) -> list[np.ndarray]:
    session = sim_session(seed=2)
    session.loop.keep_images = True
    played = session.run(ScheduleProgram(random_schedule(revolutions, 0.6, seed=2)))
    return [image for revolution in played for image in revolution.images]


def pyav(
    images: list[np.ndarray], path: Path, preset: Preset = DEFAULT_PRESET
) -> tuple[float, list[np.ndarray]]:
    writer = VideoWriter(path, PERIOD_S, preset)
    started = time.process_time()
    for pts, image in enumerate(images):
        writer.write(image, pts)
    writer.close()
    cost = (time.process_time() - started) / len(images)
    return cost, [image for _, image in read_video(path, PERIOD_S)]


def opencv(images: list[np.ndarray], path: Path) -> tuple[float, list[np.ndarray]]:
    if cv2.VideoWriter(
        str(path), cv2.VideoWriter_fourcc(*"avc1"), 1 / PERIOD_S, (160, 120)
    ).isOpened():
        raise RuntimeError("this OpenCV has an H.264 encoder after all: measure it too")
    path.unlink(missing_ok=True)
    rows, columns = images[0].shape[:2]
    writer = cv2.VideoWriter(
        str(path), cv2.VideoWriter_fourcc(*"mp4v"), 1 / PERIOD_S, (columns, rows)
    )
    started = time.process_time()
    for image in images:
        writer.write(image)
    writer.release()
    cost = (time.process_time() - started) / len(images)
    capture, decoded = cv2.VideoCapture(str(path)), []
    while (read := capture.read())[0]:
        decoded.append(read[1])
    return cost, decoded


def seen_again(originals: list[np.ndarray], decoded: list[np.ndarray]) -> dict[str, float]:
    flips, errors, ties = 0, [0.0], 0
    for original, image in zip(originals, decoded, strict=True):
        truth, seen = detect(original, THRESHOLDS), detect(image, THRESHOLDS)
        flips += truth.ok != seen.ok
        if is_tie(image, THRESHOLDS) or is_tie(original, THRESHOLDS):
            ties += 1
        elif truth.ok and seen.ok:
            errors.append(abs(truth.h_px - seen.h_px))
    return {"ok_flips": flips, "max_h_error_px": max(errors), "ties": ties}


def main() -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--revolutions", type=int, default=100)
    args = parser.parse_args()
    images = filmed(args.revolutions)
    large = [cv2.resize(image, (640, 480), interpolation=cv2.INTER_LINEAR) for image in images]
    directory = Path(tempfile.mkdtemp(prefix="gyre-codecs-"))
    figures: dict = {"frames": len(images)}
    for name, encode, frames in (
        ("pyav_h264_444", pyav, images),
        ("opencv_mp4v", opencv, images),
        ("pyav_h264_444_640x480", pyav, large),
    ):
        seen = images if frames is images else None
        figures[name] = measured(encode, frames, directory / f"{name}.mp4", seen)
        show(name, figures[name])
    figures["presets"] = {DEFAULT_PRESET: figures["pyav_h264_444"]}
    for preset in FASTER_PRESETS:
        encode = functools.partial(pyav, preset=preset)
        path = directory / f"pyav_h264_444_{preset}.mp4"
        figures["presets"][preset] = measured(encode, images, path, images)
        show(f"pyav_h264_444, preset {preset}", figures["presets"][preset])
    return figures


def measured(
    encode: Callable[[list[np.ndarray], Path], tuple[float, list[np.ndarray]]],
    frames: list[np.ndarray],
    path: Path,
    originals: list[np.ndarray] | None,
) -> dict:
    """One encoder's cost and bytes; with the originals, what the vision sees again."""
    cost_s, decoded = encode(frames, path)
    result = {
        "encode_ms_per_frame": 1000 * cost_s,
        "mb_per_rig_hour": path.stat().st_size / len(frames) * FRAMES_PER_HOUR / 1e6,
    }
    return result if originals is None else result | seen_again(originals, decoded)


def show(name: str, result: dict) -> None:
    print(f"{name}: " + ", ".join(f"{key} {value:.3g}" for key, value in result.items()))


if __name__ == "__main__":
    record("video_codecs", main())
