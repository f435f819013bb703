"""A dataset to download: runs exported as `gyre import` reads them (app.storage.datasets),
zipped into a scratch file that the caller sends and then removes (`discard`): a dataset holds
up to 100 runs' videos, more than a server should keep in memory for one request."""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from collections.abc import Sequence
from pathlib import Path

from sqlalchemy.orm import Session

from app.service.errors import NotFound

# The folder the zip file holds the dataset's files in.
ZIP_FOLDER = "gyre-dataset"


def dataset_zip(session: Session, run_ids: Sequence[int], video_dir: Path) -> Path:
    """The runs' transitions.parquet, frames.parquet, their videos found in `video_dir` and
    manifest.json as a new zip file in a scratch folder of its own (`discard` it once sent);
    NotFound naming the runs that are not stored. Nothing is left behind when it fails."""
    from app.storage.datasets import RunsNotFound, export_dataset  # see app.service's docstring

    scratch = Path(tempfile.mkdtemp(prefix="gyre-dataset-"))
    directory, path = scratch / "dataset", scratch / "dataset.zip"
    try:
        export_dataset(session, sorted(set(run_ids)), directory, video_dir)
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zipped:
            for file in sorted(directory.iterdir()):
                zipped.write(file, f"{ZIP_FOLDER}/{file.name}")
        shutil.rmtree(directory)  # the zip holds it now
    except RunsNotFound as error:
        discard(path)
        raise NotFound(str(error)) from None
    except BaseException:
        discard(path)
        raise
    return path


def discard(path: Path) -> None:
    """Remove a zip file made by `dataset_zip`, with its scratch folder."""
    shutil.rmtree(path.parent, ignore_errors=True)
