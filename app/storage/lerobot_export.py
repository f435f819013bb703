"""Runs as a LeRobot dataset (the layout LeRobot's `LeRobotDataset` reads, codebase v3.0), for
the robot-learning tools that read one: each run an episode, each frame row a frame with its
camera image, what the camera measured as the state and the servo targets as the action.

    meta/info.json                            fps, features, path templates, totals
    meta/stats.json                           each feature's min, max, mean, std and count
    meta/tasks.parquet                        the tasks (a run's kind and schedule) by text
    meta/episodes/chunk-000/file-000.parquet  per episode: its length, where its rows and video are
    data/chunk-CCC/file-FFF.parquet           an episode's frames, one file per episode
    videos/observation.images.camera/chunk-CCC/file-FFF.mp4   the runs' videos, as recorded

Where it parts from what LeRobot's own recorder writes, and why:
- `fps` is the loop's rate, 1 / frame period: 11.11 for the paper's 90 ms, where LeRobot's
  recorder writes an integer. A reader's 1 / fps is then the period the frames were taken at.
- A frame's `timestamp` is its time in its run's video, which begins with the revolutions that
  led to the run's first transition: an episode's first timestamp is that lead-in (1.44 s after
  two settle holds), and `from_timestamp` is 0. LeRobot's recorder starts each episode at 0 and
  offsets it by `from_timestamp`; its reader adds the two in float32, which past 2¹⁰ s misses a
  frame by more than its 10⁻⁴ s tolerance, and a run may be hours long. The camera's own clock
  is `camera_time_s`.
- The video is Gyre's own file, copied as recorded: H.264 in 4:4:4 (`app.storage.video`: the
  vision classifies pixels by colour), where LeRobot's default is AV1 in 4:2:0; a second
  encoding would move some frames' H by a pixel.
- `detected` and `camera_time_s` are not `observation.*`: LeRobot feeds every observation to a
  policy. H and the centroids are NaN in `observation.state` where not seen (`detected` false).
- No per-episode statistics: only the dataset's, in meta/stats.json.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Iterator, Sequence
from contextlib import closing, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.storage.datasets import (
    DatasetError,
    copy_file,
    create_file,
    make_empty_directory,
    stored_runs,
)
from app.storage.models import FrameRow, Run, VideoRow
from app.storage.video import ImagesAtPts, VideoError, read_video
from app.storage.video_files import VideoUnavailable, run_video

CODEBASE_VERSION = "v3.0"
ROBOT_TYPE = "gyre_ball_swing"
CAMERA = "observation.images.camera"
CHUNKS_SIZE = 1000  # files per chunk directory, as LeRobot's
# The file sizes LeRobot's own writer aims at (its tools read them); ours are a file per episode
# and the runs' videos as they are.
DATA_FILES_SIZE_MB = 100
VIDEO_FILES_SIZE_MB = 200
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-000/file-000.parquet"
TASKS_PATH = "meta/tasks.parquet"
STATE_NAMES = ["h_px", "ball_x_px", "ball_y_px", "patch_x_px", "patch_y_px"]
ACTION_NAMES = ["target_1_notches", "target_2_notches"]
# The frame columns besides the image: LeRobot's feature description of each, and its Arrow type
# (a feature of shape [1] is a plain column, a longer one a fixed-size list).
COLUMNS: dict[str, tuple[dict[str, Any], pa.DataType]] = {
    "observation.state": (
        {"dtype": "float32", "shape": [len(STATE_NAMES)], "names": STATE_NAMES},
        pa.list_(pa.float32(), len(STATE_NAMES)),
    ),
    "detected": ({"dtype": "bool", "shape": [1], "names": None}, pa.bool_()),
    "camera_time_s": ({"dtype": "float64", "shape": [1], "names": None}, pa.float64()),
    "action": (
        {"dtype": "float32", "shape": [len(ACTION_NAMES)], "names": ACTION_NAMES},
        pa.list_(pa.float32(), len(ACTION_NAMES)),
    ),
    "revolution": ({"dtype": "int64", "shape": [1], "names": None}, pa.int64()),
    "timestamp": ({"dtype": "float32", "shape": [1], "names": None}, pa.float32()),
    "frame_index": ({"dtype": "int64", "shape": [1], "names": None}, pa.int64()),
    "episode_index": ({"dtype": "int64", "shape": [1], "names": None}, pa.int64()),
    "index": ({"dtype": "int64", "shape": [1], "names": None}, pa.int64()),
    "task_index": ({"dtype": "int64", "shape": [1], "names": None}, pa.int64()),
}
FRAME_SCHEMA = pa.schema([(name, arrow) for name, (_, arrow) in COLUMNS.items()])
# pandas' own description of a table indexed by its `task` column (the metadata pandas writes
# and reads back as the index): LeRobot reads tasks.parquet with pandas and looks tasks up by it.
TASKS_PANDAS_METADATA = {
    "index_columns": ["task"],
    "column_indexes": [],
    "columns": [
        {
            "name": "task_index",
            "field_name": "task_index",
            "pandas_type": "int64",
            "numpy_type": "int64",
            "metadata": None,
        },
        {
            "name": "task",
            "field_name": "task",
            "pandas_type": "unicode",
            "numpy_type": "object",
            "metadata": None,
        },
    ],
}


class EpisodeRefused(DatasetError):
    """Runs LeRobot's layout cannot hold (no frames, not the whole video here, another camera, no
    frame that saw the ball or the patch): the message names them and says why."""


@dataclass(frozen=True)
class LeRobotExport:
    """What was written."""

    episodes: int
    frames: int
    tasks: list[str]


@dataclass(frozen=True)
class _Episode:
    run: Run
    frames: list[FrameRow]
    video: VideoRow
    video_file: Path
    task: str

    @property
    def start_pts(self) -> int:
        return self.frames[0].video_pts


def export_lerobot(
    session: Session, run_ids: Sequence[int], out: Path, video_dir: Path
) -> LeRobotExport:
    """Write the runs, in id order, as a LeRobot dataset into `out`, a new or empty directory.

    RunsNotFound for unknown ids; EpisodeRefused before anything is written for a run with no
    frame, without its whole video here, or of another frame period or camera than the first,
    and while writing for a video that cannot be read or lacks a frame's image, or a state
    dimension no frame saw; DatasetError for a file that cannot be written. If writing fails,
    what was written goes."""
    episodes = [_episode(session, run, video_dir) for run in stored_runs(session, run_ids)]
    camera = _common_camera(episodes)
    tasks = sorted({episode.task for episode in episodes})
    make_empty_directory(out)
    with _emptied_on_failure(out):
        stats = _Stats()
        first_index = 0
        entries = []
        video_numbers: dict[str, int] = {}  # a run's video file → its number in the dataset
        for number, episode in enumerate(episodes):
            rows = _frame_rows(episode, number, first_index, tasks.index(episode.task))
            _write_table(out / _path(DATA_PATH, number), pa.Table.from_pylist(rows, FRAME_SCHEMA))
            stats.add_rows(rows)
            _add_images(episode, stats)
            if episode.video.path not in video_numbers:
                video_numbers[episode.video.path] = len(video_numbers)
                target = out / _path(VIDEO_PATH, video_numbers[episode.video.path])
                target.parent.mkdir(parents=True, exist_ok=True)
                copy_file(episode.video_file, target)
            entries.append(_entry(episode, number, first_index, video_numbers[episode.video.path]))
            first_index += len(episode.frames)
        _write_table(out / EPISODES_PATH, pa.Table.from_pylist(entries))
        _write_tasks(out / TASKS_PATH, tasks)
        _write_json(out / "meta/stats.json", stats.result())
        _write_json(out / "meta/info.json", _info(len(episodes), first_index, len(tasks), camera))
    return LeRobotExport(len(episodes), first_index, tasks)


def _episode(session: Session, run: Run, video_dir: Path) -> _Episode:
    frames = list(
        session.scalars(select(FrameRow).where(FrameRow.run_id == run.id).order_by(FrameRow.index))
    )
    if not frames:
        raise EpisodeRefused(f"run {run.id} has no frames (pruned?): an episode needs them")
    try:
        video, path = run_video(session, run.id, video_dir)
    except VideoUnavailable as error:
        raise EpisodeRefused(f"{error}; a LeRobot episode needs every frame's image") from None
    if video.status != "complete" or video.dropped_frames:
        raise EpisodeRefused(
            f"run {run.id}'s video is {video.status} with {video.dropped_frames} frames dropped; "
            "a LeRobot episode needs the whole video"
        )
    first = frames[0].video_pts
    if first is None or [f.video_pts for f in frames] != list(range(first, first + len(frames))):
        raise EpisodeRefused(
            f"run {run.id}'s frames are not one after another in its video; a LeRobot episode "
            "needs them so"
        )
    task = run.kind if run.schedule is None else f"{run.kind}: {run.schedule}"
    return _Episode(run, frames, video, path, task)


@dataclass(frozen=True)
class _Camera:
    period_s: float
    width_px: int
    height_px: int
    codec: str  # as VideoRow.codec: "h264 yuv444p"


def _common_camera(episodes: list[_Episode]) -> _Camera:
    """The frame period, image size and codec all the episodes share (a LeRobot dataset has one
    of each)."""
    cameras = {
        e.run.id: _Camera(
            e.video.frame_period_s, e.video.width_px, e.video.height_px, e.video.codec
        )
        for e in episodes
    }
    if len(set(cameras.values())) != 1:
        raise EpisodeRefused(
            f"the runs' cameras differ, {cameras}; a LeRobot dataset has one: export them apart"
        )
    return next(iter(cameras.values()))


def _frame_rows(
    episode: _Episode, number: int, first_index: int, task_index: int
) -> list[dict[str, Any]]:
    def number_or_nan(value: float | None) -> float:
        return np.nan if value is None else value

    period_s = episode.video.frame_period_s
    return [
        {
            "observation.state": [
                number_or_nan(v)
                for v in (frame.h, frame.ball_x, frame.ball_y, frame.patch_x, frame.patch_y)
            ],
            "detected": frame.ok,
            "camera_time_s": frame.t,
            "action": [frame.target_1, frame.target_2],
            "revolution": frame.revolution,
            "timestamp": frame.video_pts * period_s,
            "frame_index": k,
            "episode_index": number,
            "index": first_index + k,
            "task_index": task_index,
        }
        for k, frame in enumerate(episode.frames)
    ]


def _add_images(episode: _Episode, stats: _Stats) -> None:
    """The episode's images, each at its frame's pts in the run's video, into the statistics."""
    frames = read_video(episode.video_file, episode.video.frame_period_s)
    try:
        with closing(frames):
            images = ImagesAtPts(frames)
            for frame in episode.frames:
                image = images.at(frame.video_pts)
                if image is None:
                    raise EpisodeRefused(
                        f"run {episode.run.id}'s video lacks the image of frame {frame.index} "
                        f"(pts {frame.video_pts}); a LeRobot episode needs every frame's image"
                    )
                stats.add_image(image)
    except VideoError as error:
        raise EpisodeRefused(f"run {episode.run.id}'s video cannot be read: {error}") from None


def _entry(episode: _Episode, number: int, first_index: int, video_number: int) -> dict[str, Any]:
    """The episode's row of meta/episodes: where its frames are, and its stretch of video file
    `video_number` (its timestamps are the video's own, so it starts at 0)."""
    chunk, file = divmod(number, CHUNKS_SIZE)
    video_chunk, video_file = divmod(video_number, CHUNKS_SIZE)
    length = len(episode.frames)
    return {
        "episode_index": number,
        "tasks": [episode.task],
        "length": length,
        "data/chunk_index": chunk,
        "data/file_index": file,
        "dataset_from_index": first_index,
        "dataset_to_index": first_index + length,
        f"videos/{CAMERA}/chunk_index": video_chunk,
        f"videos/{CAMERA}/file_index": video_file,
        f"videos/{CAMERA}/from_timestamp": 0.0,
        f"videos/{CAMERA}/to_timestamp": (episode.start_pts + length)
        * episode.video.frame_period_s,
        "meta/episodes/chunk_index": 0,
        "meta/episodes/file_index": 0,
        "gyre/run_id": episode.run.id,
        "gyre/rig": episode.run.rig,
    }


def _info(episodes: int, frames: int, tasks: int, camera: _Camera) -> dict[str, Any]:
    fps = 1 / camera.period_s
    codec, _, pixel_format = camera.codec.partition(" ")
    video = {
        "dtype": "video",
        "shape": [camera.height_px, camera.width_px, 3],
        "names": ["height", "width", "channels"],
        "info": {
            "video.height": camera.height_px,
            "video.width": camera.width_px,
            "video.codec": codec,
            "video.pix_fmt": pixel_format,
            "video.is_depth_map": False,
            "video.fps": fps,
            "video.channels": 3,
            "has_audio": False,
        },
    }
    return {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": ROBOT_TYPE,
        "total_episodes": episodes,
        "total_frames": frames,
        "total_tasks": tasks,
        "chunks_size": CHUNKS_SIZE,
        "data_files_size_in_mb": DATA_FILES_SIZE_MB,
        "video_files_size_in_mb": VIDEO_FILES_SIZE_MB,
        "fps": fps,
        "splits": {"train": f"0:{episodes}"},
        "data_path": DATA_PATH,
        "video_path": VIDEO_PATH,
        "features": {CAMERA: video} | {name: spec for name, (spec, _) in COLUMNS.items()},
    }


class _Stats:
    """Each feature's min, max, mean, std and count over the dataset's frames (NaN, a value not
    seen, left out); the image's per channel, RGB scaled to [0, 1], shaped (3, 1, 1) as
    LeRobot's. The image's are OpenCV's per-image reductions, combined: numpy's over the pixels
    cost 2 ms a frame, more than decoding it."""

    def __init__(self) -> None:
        self._columns: dict[str, list[np.ndarray]] = {name: [] for name in COLUMNS}
        self._images = 0
        self._sum = np.zeros(3)  # of the images' means, BGR, in [0, 255]
        self._squares = np.zeros(3)  # of their mean squares
        self._min = np.full(3, 255.0)
        self._max = np.zeros(3)

    def add_rows(self, rows: list[dict[str, Any]]) -> None:
        for name, values in self._columns.items():
            column = np.array([row[name] for row in rows], dtype=float)
            values.append(column.reshape(len(rows), -1))

    def add_image(self, bgr: np.ndarray) -> None:
        mean, std = (v.ravel() for v in cv2.meanStdDev(bgr))
        self._images += 1
        self._sum += mean
        self._squares += std**2 + mean**2
        for channel, plane in enumerate(cv2.split(bgr)):
            low, high, _, _ = cv2.minMaxLoc(plane)
            self._min[channel] = min(self._min[channel], low)
            self._max[channel] = max(self._max[channel], high)

    def result(self) -> dict[str, dict[str, list[Any]]]:
        stats = {
            name: _column_stats(name, np.vstack(parts)) for name, parts in self._columns.items()
        }
        mean = self._sum / self._images
        std = np.sqrt(np.maximum(self._squares / self._images - mean**2, 0.0))
        channels = {"min": self._min, "max": self._max, "mean": mean, "std": std}
        stats[CAMERA] = {  # BGR → RGB, [0, 255] → [0, 1]
            key: (v[::-1] / 255).reshape(3, 1, 1).tolist() for key, v in channels.items()
        }
        stats[CAMERA]["count"] = [self._images]
        return stats


def _column_stats(name: str, values: np.ndarray) -> dict[str, list[Any]]:
    """Per dimension over the values seen (not NaN), the count the frames' (LeRobot's shape);
    EpisodeRefused for a dimension no frame saw, which no statistic can describe."""
    seen = [column[~np.isnan(column)] for column in values.T]
    names = COLUMNS[name][0]["names"] or [name]
    if unseen := [names[i] for i, v in enumerate(seen) if not len(v)]:
        raise EpisodeRefused(f"no frame of these runs saw {', '.join(unseen)}: nothing to learn")
    return {
        key: [float(reduce(v)) for v in seen]
        for key, reduce in (("min", np.min), ("max", np.max), ("mean", np.mean), ("std", np.std))
    } | {"count": [len(values)]}


def _path(template: str, number: int) -> str:
    chunk, file = divmod(number, CHUNKS_SIZE)
    return template.format(video_key=CAMERA, chunk_index=chunk, file_index=file)


def _write_table(path: Path, table: pa.Table) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with create_file(path) as handle:
        pq.write_table(table, handle)


def _write_tasks(path: Path, tasks: list[str]) -> None:
    table = pa.table({"task_index": list(range(len(tasks))), "task": tasks})
    metadata = {b"pandas": json.dumps(TASKS_PANDAS_METADATA).encode()}
    _write_table(path, table.replace_schema_metadata(metadata))


def _write_json(path: Path, value: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with create_file(path) as handle:
        handle.write(json.dumps(value, indent=2).encode())


@contextmanager
def _emptied_on_failure(out: Path) -> Iterator[None]:
    """`out` (found empty) emptied again if the block fails, since a part of a dataset would read
    as the whole; a file that cannot be written a DatasetError saying so."""
    try:
        yield
    except BaseException as error:
        for child in out.iterdir():
            if child.is_dir() and not child.is_symlink():
                shutil.rmtree(child, ignore_errors=True)
            else:
                child.unlink(missing_ok=True)
        if isinstance(error, OSError):
            raise DatasetError(f"cannot write into {out}: {error.strerror or error}") from None
        raise
