"""Runs: start exploration, evaluation and control; list them; read their transitions, frames and
video; export one as MCAP; see one again with other vision thresholds; delete them."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter
from fastapi.responses import FileResponse, StreamingResponse
from starlette.background import BackgroundTask

from app.api.deps import IdPath, RigDep, SessionDep, SessionFactoryDep, SettingsDep, unprocessable
from app.api.errors import errors
from app.api.paging import Page, paging, rig_filter
from app.api.schemas import (
    ControlIn,
    EvaluationIn,
    ExplorationIn,
    FrameOut,
    RevisionIn,
    RunOut,
    TransitionOut,
)
from app.service import catalog, revision, run_files, runs, scratch
from app.service.errors import Invalid

router = APIRouter(prefix="/runs", tags=["runs"])
RunsPaging = paging(default=100, maximum=1000)
TransitionsPaging = paging(default=1000, maximum=10_000)
FramesPaging = paging(default=500, maximum=5000)


@router.post("/exploration", status_code=201, responses=errors(409))
def start_exploration(body: ExplorationIn, session: SessionDep, rig: RigDep) -> RunOut:
    try:
        return RunOut.of(runs.start_exploration(session, rig, body.model_dump()))
    except Invalid as error:  # a schedule that cannot be built (too long)
        raise unprocessable(error.field, error.message) from None


@router.post("/evaluation", status_code=201, responses=errors(404, 409))
def start_evaluation(body: EvaluationIn, session: SessionDep, rig: RigDep) -> RunOut:
    run = runs.start_evaluation(session, rig, body.policy_id, body.revolutions, body.alpha)
    return RunOut.of(run)


@router.post("/control", status_code=201, responses=errors(404, 409))
def start_control(body: ControlIn, session: SessionDep, rig: RigDep) -> RunOut:
    """Control with the given policy, or with the active one when no policy_id is given."""
    return RunOut.of(runs.start_control(session, rig, body.policy_id))


@router.post("/{run_id:id}/revision", status_code=201, responses=errors(404, 409))
def revise_run(
    run_id: IdPath, body: RevisionIn, session: SessionDep, settings: SettingsDep
) -> RunOut:
    """See the run's video again with other vision thresholds (operator only): a new run, its
    frames and transitions recomputed from the images, its provenance naming the source run and
    the thresholds (`revision`). 409 for a run still recording or without a video here."""
    change = body.thresholds.model_dump(exclude_none=True)
    return RunOut.of(revision.revise_run(session, run_id, change, settings.video_dir))


@router.get("")
def list_runs(
    session: SessionDep,
    paged: RunsPaging,
    rig: rig_filter("only this rig's runs") = None,
) -> Page[RunOut]:
    """Every rig's runs in this database, newest first (`rig`: one rig's)."""
    total, stored = catalog.runs(session, rig, **paged.window)
    return paged.page([RunOut.of(run) for run in stored], total)


@router.get("/{run_id:id}", responses=errors(404))
def read_run(run_id: IdPath, session: SessionDep) -> RunOut:
    return RunOut.of(catalog.run(session, run_id))


@router.delete("/{run_id:id}", status_code=204, responses=errors(404, 409))
def remove_run(run_id: IdPath, session: SessionDep, settings: SettingsDep) -> None:
    """Delete a run that is not running, with its transitions, frames and video (operator
    only); the models fitted on it stay, their `run_ids` naming it (app.storage.run_deletion).
    409 while it runs or its video is still being written."""
    runs.delete_run(session, run_id, settings.video_dir)


@router.get(
    "/{run_id:id}/transitions",
    responses={
        200: {"content": {"text/csv": {}}, "description": "a page, or all of them as CSV"},
        **errors(404),
    },
)
def read_transitions(
    run_id: IdPath,
    session: SessionDep,
    session_factory: SessionFactoryDep,
    paged: TransitionsPaging,
    format: Literal["json", "csv"] = "json",
) -> Page[TransitionOut]:
    """A page of the run's transitions in order; `format=csv`: all of them, streamed."""
    if format == "csv":
        return StreamingResponse(
            catalog.transitions_csv(session, session_factory, run_id),
            media_type="text/csv",
            headers={"Content-Disposition": f'attachment; filename="run_{run_id}_transitions.csv"'},
        )
    total, transitions = catalog.transitions(session, run_id, **paged.window)
    items = [TransitionOut.model_validate(t, from_attributes=True) for t in transitions]
    return paged.page(items, total)


@router.get("/{run_id:id}/frames", responses=errors(404))
def read_frames(run_id: IdPath, session: SessionDep, paged: FramesPaging) -> Page[FrameOut]:
    total, frames = catalog.frames(session, run_id, **paged.window)
    return paged.page([FrameOut.model_validate(f, from_attributes=True) for f in frames], total)


@router.get(
    "/{run_id:id}/video",
    response_class=FileResponse,
    responses={
        200: {"content": {run_files.MEDIA_TYPE: {}}, "description": "the run's video"},
        **errors(404),
    },
)
def read_video(run_id: IdPath, session: SessionDep, settings: SettingsDep) -> FileResponse:
    """The run's camera frames as an MP4 (H.264; byte ranges, so a player seeks): frame row k
    is shown at its `video_pts` × `video.frame_period_s`. 404 while it is still being written,
    or when there is none here."""
    return FileResponse(
        run_files.video_file(session, run_id, settings.video_dir),
        media_type=run_files.MEDIA_TYPE,
        filename=f"run_{run_id}.mp4",
        content_disposition_type="inline",
    )


@router.get(
    "/{run_id:id}/mcap",
    response_class=FileResponse,
    responses={
        200: {"content": {"application/octet-stream": {}}, "description": "the run as MCAP"},
        **errors(404, 409),
    },
)
def download_mcap(run_id: IdPath, session: SessionDep, settings: SettingsDep) -> FileResponse:
    """The run as an MCAP file for Foxglove (docs/foxglove.md): camera, detections, H, H̄,
    actions, servo targets and provenance on one timeline. 409 for a run whose times MCAP cannot
    hold (before 1970, after 2106)."""
    path = run_files.mcap_file(session, run_id, settings.video_dir)
    return FileResponse(
        path,
        media_type="application/octet-stream",
        filename=path.name,
        background=BackgroundTask(scratch.discard, path),
    )
