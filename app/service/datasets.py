"""A dataset to download: runs exported as `gyre import` reads them (app.storage.datasets) or in
LeRobot's layout (app.storage.lerobot_export), zipped into a scratch file that the caller sends
and then removes (`scratch.discard`): a dataset holds up to 100 runs' videos, more than a server
should keep in memory for one request."""

from __future__ import annotations

import shutil
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

from sqlalchemy.orm import Session

from app.service.errors import Conflict, NotFound
from app.service.scratch import scratch_file

DatasetLayout = Literal["gyre", "lerobot"]
# The folder the zip file holds the dataset's files in, per layout.
ZIP_FOLDERS: dict[DatasetLayout, str] = {"gyre": "gyre-dataset", "lerobot": "gyre-lerobot"}


def dataset_zip(
    session: Session, run_ids: Sequence[int], video_dir: Path, layout: DatasetLayout = "gyre"
) -> Path:
    """The runs as a new zip file in a scratch folder of its own (`scratch.discard` it once sent):
    for `gyre`, transitions.parquet, frames.parquet, their videos found in `video_dir` and
    manifest.json; for `lerobot`, LeRobot's layout. NotFound naming the runs that are not
    stored; Conflict, saying why, for a run LeRobot's layout cannot hold (one without its whole
    video here, say). Nothing is left behind when it fails."""
    from app.storage.datasets import RunsNotFound, export_dataset  # see app.service's docstring
    from app.storage.lerobot_export import EpisodeRefused, export_lerobot

    export = export_dataset if layout == "gyre" else export_lerobot
    with scratch_file("gyre-dataset-", "dataset.zip") as path:
        directory = path.parent / "dataset"
        try:
            export(session, sorted(set(run_ids)), directory, video_dir)
        except RunsNotFound as error:
            raise NotFound(str(error)) from None
        except EpisodeRefused as error:
            raise Conflict(str(error)) from None
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zipped:
            for file in sorted(p for p in directory.rglob("*") if p.is_file()):
                zipped.write(file, f"{ZIP_FOLDERS[layout]}/{file.relative_to(directory)}")
        shutil.rmtree(directory)  # the zip holds it now
    return path
