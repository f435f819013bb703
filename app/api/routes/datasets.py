"""Datasets: a download of runs as Parquet tables, their videos and a JSON manifest, or in
LeRobot's layout, zipped."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query
from fastapi.responses import FileResponse
from starlette.background import BackgroundTask

from app.api.deps import SessionDep, SettingsDep
from app.api.errors import ErrorOut, errors
from app.api.schemas import MAX_ID
from app.service import datasets, scratch

router = APIRouter(prefix="/datasets", tags=["datasets"])
MAX_DATASET_RUNS = 100


def decimal_up_to(bound: int) -> str:
    """A regex for the integers 1 … bound written without leading zeros, so that the schema
    itself bounds the ids (a fuzzer's schema-valid ids are then ids the route accepts)."""
    digits = str(bound)
    options = [f"[1-9][0-9]{{0,{len(digits) - 2}}}"] if len(digits) > 1 else []  # fewer digits
    for i, digit in enumerate(digits):  # the bound's first i digits, then a smaller one
        lowest = 1 if i == 0 else 0
        if int(digit) > lowest:
            rest = len(digits) - i - 1
            options.append(f"{digits[:i]}[{lowest}-{int(digit) - 1}][0-9]{{{rest}}}")
    options.append(digits)
    return "(?:" + "|".join(options) + ")"


RUN_ID = decimal_up_to(MAX_ID)
RUN_IDS = f"^{RUN_ID}(,{RUN_ID}){{0,{MAX_DATASET_RUNS - 1}}}$"


@router.get(
    "",
    response_class=FileResponse,
    responses={
        200: {"content": {"application/zip": {}}, "description": "the dataset as a zip file"},
        **errors(404),  # a run is not found
        409: {"model": ErrorOut, "description": "a run LeRobot's layout cannot hold; it is named"},
    },
)
def download_dataset(
    session: SessionDep,
    settings: SettingsDep,
    run_ids: Annotated[
        str,
        Query(
            pattern=RUN_IDS, description=f"run ids, comma-separated (at most {MAX_DATASET_RUNS})"
        ),
    ],
    layout: Annotated[
        datasets.DatasetLayout,
        Query(
            description="gyre: as `gyre import` reads it; lerobot: LeRobot's v3.0 layout, each "
            "run with its whole video (docs/lerobot.md)"
        ),
    ] = "gyre",
) -> FileResponse:
    """The runs as `gyre import` reads them (transitions.parquet, frames.parquet, the videos of
    the runs that have one, manifest.json), or in LeRobot's layout; sent from a file, which is
    removed once sent."""
    ids = sorted({int(part) for part in run_ids.split(",")})
    path = datasets.dataset_zip(session, ids, settings.video_dir, layout)
    prefix = "lerobot_runs_" if layout == "lerobot" else "runs_"
    return FileResponse(
        path,
        media_type="application/zip",
        filename=prefix + "_".join(map(str, ids[:10])) + ".zip",
        background=BackgroundTask(scratch.discard, path),
    )
