"""A dataset to download: runs exported as `gyre import` reads them (app.storage.datasets),
zipped into a scratch file that the caller sends and then removes (`scratch.discard`): a
dataset holds up to 100 runs' videos, more than a server should keep in memory for one
request."""

from __future__ import annotations

import shutil
import zipfile
from collections.abc import Sequence
from pathlib import Path

from sqlalchemy.orm import Session

from app.service.errors import NotFound
from app.service.scratch import scratch_file

# The folder the zip file holds the dataset's files in.
ZIP_FOLDER = "gyre-dataset"


def dataset_zip(session: Session, run_ids: Sequence[int], video_dir: Path) -> Path:
    """The runs' transitions.parquet, frames.parquet, their videos found in `video_dir` and
    manifest.json as a new zip file in a scratch folder of its own (`scratch.discard` it once sent);
    NotFound naming the runs that are not stored. Nothing is left behind when it fails."""
    from app.storage.datasets import RunsNotFound, export_dataset  # see app.service's docstring

    with scratch_file("gyre-dataset-", "dataset.zip") as path:
        directory = path.parent / "dataset"
        try:
            export_dataset(session, sorted(set(run_ids)), directory, video_dir)
        except RunsNotFound as error:
            raise NotFound(str(error)) from None
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zipped:
            for file in sorted(directory.iterdir()):
                zipped.write(file, f"{ZIP_FOLDER}/{file.name}")
        shutil.rmtree(directory)  # the zip holds it now
    return path
