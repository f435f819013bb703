"""A dataset to download: runs exported as `gyre import` reads them (app.storage.datasets),
zipped in memory."""

from __future__ import annotations

import io
import tempfile
import zipfile
from collections.abc import Sequence
from pathlib import Path

from sqlalchemy.orm import Session

from app.service.errors import NotFound

# The folder the zip file holds the dataset's files in.
ZIP_FOLDER = "gyre-dataset"


def dataset_zip(session: Session, run_ids: Sequence[int], video_dir: Path) -> bytes:
    """The runs' transitions.parquet, frames.parquet, their videos found in `video_dir` and
    manifest.json as a zip file; NotFound naming the runs that are not stored."""
    from app.storage.datasets import RunsNotFound, export_dataset  # see app.service's docstring

    with tempfile.TemporaryDirectory() as scratch:
        directory = Path(scratch) / "dataset"
        try:
            export_dataset(session, sorted(set(run_ids)), directory, video_dir)
        except RunsNotFound as error:
            raise NotFound(str(error)) from None
        archive = io.BytesIO()
        with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as zipped:
            for path in sorted(directory.iterdir()):
                zipped.write(path, f"{ZIP_FOLDER}/{path.name}")
    return archive.getvalue()
