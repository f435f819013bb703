"""Datasets: a download of runs as Parquet tables and a JSON manifest, zipped."""

from __future__ import annotations

import io
import tempfile
import zipfile
from pathlib import Path
from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, Response

from app.api.deps import SessionDep, unprocessable
from app.api.schemas import MAX_ID
from app.storage.datasets import DatasetError, export_dataset

router = APIRouter(prefix="/datasets", tags=["datasets"])
MAX_DATASET_RUNS = 100
RUN_IDS = r"^[1-9][0-9]{0,18}(,[1-9][0-9]{0,18}){0,99}$"


@router.get(
    "",
    response_class=Response,
    responses={
        200: {"content": {"application/zip": {}}, "description": "the dataset as a zip file"},
        404: {"description": "a run is not found"},
    },
)
def download_dataset(
    session: SessionDep,
    run_ids: Annotated[
        str,
        Query(
            pattern=RUN_IDS, description=f"run ids, comma-separated (at most {MAX_DATASET_RUNS})"
        ),
    ],
) -> Response:
    """The runs as `gyre import` reads them: transitions.parquet, frames.parquet, manifest.json."""
    ids = [int(part) for part in run_ids.split(",")]
    if max(ids) > MAX_ID:
        raise unprocessable("run_ids", f"run ids are at most {MAX_ID}")
    with tempfile.TemporaryDirectory() as scratch:
        directory = Path(scratch) / "dataset"
        try:
            export_dataset(session, sorted(set(ids)), directory)
        except DatasetError as error:
            raise HTTPException(404, str(error)) from None
        archive = io.BytesIO()
        with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as zipped:
            for path in sorted(directory.iterdir()):
                zipped.write(path, f"gyre-dataset/{path.name}")
    name = "runs_" + "_".join(map(str, sorted(set(ids))[:10])) + ".zip"
    return Response(
        archive.getvalue(),
        media_type="application/zip",
        headers={"Content-Disposition": f'attachment; filename="{name}"'},
    )
