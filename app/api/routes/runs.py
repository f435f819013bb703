"""Runs: start exploration, evaluation and control; list them; read their transitions, frames and
video; export one as MCAP; see one again with other vision thresholds; delete them."""

from __future__ import annotations

import csv
import io
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Query, Request
from fastapi.responses import FileResponse, StreamingResponse
from sqlalchemy import select
from sqlalchemy.orm import sessionmaker
from starlette.background import BackgroundTask

from app.api.deps import IdPath, RigDep, SessionDep, SettingsDep, get_or_404, unprocessable
from app.api.errors import errors
from app.api.paging import Page, paging
from app.api.schemas import (
    ControlIn,
    EvaluationIn,
    ExplorationIn,
    FrameOut,
    PaperExploration,
    PlanExploration,
    RevisionIn,
    RunOut,
    TransitionOut,
)
from app.control.programs import ACTION_NAMES
from app.control.schedules import parse_plan, random_schedule
from app.service import revision, runs
from app.service.policies import PolicySpec, own_policy
from app.storage import queries
from app.storage.mcap_export import export_mcap
from app.storage.models import Run
from app.storage.video import MEDIA_TYPE
from app.storage.video_files import VideoUnavailable, run_video

router = APIRouter(prefix="/runs", tags=["runs"])
CSV_COLUMNS = ("index", "start_h_bar", "action", "h_bar", "cost", "valid")
# The body field a schedule that cannot be built is about.
SCHEDULE_FIELD = {"paper": "runs", "plan": "plan", "random": "revolutions"}
RunsPaging = paging(default=100, maximum=1000)
TransitionsPaging = paging(default=1000, maximum=10_000)
FramesPaging = paging(default=500, maximum=5000)


def run_out(run: Run, summary: tuple[float, float] | None = None) -> RunOut:
    """A stored run; an evaluation with H̄, C̄ and R̄ = H̄ − α·C̄ over its valid revolutions."""
    out = RunOut.model_validate(run, from_attributes=True)
    if run.kind != "evaluation" or summary is None:
        return out
    h_bar, c_bar = summary
    return out.model_copy(
        update={"h_bar": h_bar, "c_bar": c_bar, "r_bar": h_bar - run.alpha * c_bar}
    )


def exploration_actions(body: ExplorationIn) -> list[str]:
    """The schedule's actions; one too long (MAX_REVOLUTIONS) is refused before it is built."""
    try:
        if isinstance(body, PaperExploration):
            return body.actions()
        if isinstance(body, PlanExploration):
            return parse_plan(body.plan, ACTION_NAMES)
        return random_schedule(body.revolutions, body.p_a1, body.seed)
    except ValueError as error:
        raise unprocessable(SCHEDULE_FIELD[body.schedule], str(error)) from None


@router.post("/exploration", status_code=201, responses=errors(409))
def start_exploration(body: ExplorationIn, session: SessionDep, rig: RigDep) -> RunOut:
    actions = exploration_actions(body)
    return RunOut.of(
        runs.start_exploration(session, rig, body.schedule, body.model_dump(), actions)
    )


@router.post("/evaluation", status_code=201, responses=errors(404, 409))
def start_evaluation(body: EvaluationIn, session: SessionDep, rig: RigDep) -> RunOut:
    policy = PolicySpec.of(own_policy(session, rig, body.policy_id))
    return RunOut.of(runs.start_evaluation(session, rig, policy, body.revolutions, body.alpha))


@router.post("/control", status_code=201, responses=errors(404, 409))
def start_control(body: ControlIn, session: SessionDep, rig: RigDep) -> RunOut:
    """Control with the given policy, or with the active one when no policy_id is given."""
    policy_id = runs.control_policy_id(rig, body.policy_id)
    policy = PolicySpec.of(own_policy(session, rig, policy_id))
    return RunOut.of(runs.start_control(session, rig, policy))


@router.post("/{run_id:id}/revision", status_code=201, responses=errors(404, 409))
def revise_run(
    run_id: IdPath, body: RevisionIn, session: SessionDep, settings: SettingsDep
) -> RunOut:
    """See the run's video again with other vision thresholds (operator only): a new run, its
    frames and transitions recomputed from the images, its provenance naming the source run and
    the thresholds (`revision`). 409 for a run still recording or without a video here."""
    change = body.thresholds.model_dump(exclude_none=True)
    derived = revision.revise_run(session, run_id, change, settings.video_dir)
    return run_out(derived, queries.mean_h_bar_and_cost(session, [derived.id]).get(derived.id))


@router.get("")
def list_runs(
    session: SessionDep,
    paged: RunsPaging,
    rig: Annotated[str | None, Query(max_length=64, description="only this rig's runs")] = None,
) -> Page[RunOut]:
    """Every rig's runs in this database, newest first (`rig`: one rig's)."""
    statement = select(Run).order_by(Run.id.desc())
    if rig is not None:
        statement = statement.where(Run.rig == rig)
    total, runs = queries.page(session, statement, **paged.window)
    summaries = queries.mean_h_bar_and_cost(
        session, [run.id for run in runs if run.kind == "evaluation"]
    )
    return paged.page([run_out(run, summaries.get(run.id)) for run in runs], total)


@router.get("/{run_id:id}", responses=errors(404))
def read_run(run_id: IdPath, session: SessionDep) -> RunOut:
    run = get_or_404(session, Run, run_id, "run")
    return run_out(run, queries.mean_h_bar_and_cost(session, [run_id]).get(run_id))


@router.delete("/{run_id:id}", status_code=204, responses=errors(404, 409))
def remove_run(run_id: IdPath, session: SessionDep, settings: SettingsDep) -> None:
    """Delete a run that is not running, with its transitions, frames and video (operator
    only); the models fitted on it stay, their `run_ids` naming it (app.storage.run_deletion)."""
    runs.remove_run(session, run_id, settings.video_dir)


def transitions_csv(session_factory: sessionmaker, run_id: int) -> Iterator[str]:
    """The run's transitions as CSV text, one chunk per batch read from the database."""
    text = io.StringIO()
    writer = csv.writer(text)
    writer.writerow(CSV_COLUMNS)
    with session_factory() as session:
        for rows in queries.stream_transition_columns(session, run_id, CSV_COLUMNS):
            writer.writerows(rows)
            yield text.getvalue()
            text.seek(0)
            text.truncate()
    yield text.getvalue()


@router.get(
    "/{run_id:id}/transitions",
    responses={
        200: {"content": {"text/csv": {}}, "description": "a page, or all of them as CSV"},
        **errors(404),
    },
)
def read_transitions(
    run_id: IdPath,
    request: Request,
    session: SessionDep,
    paged: TransitionsPaging,
    format: Literal["json", "csv"] = "json",
) -> Page[TransitionOut]:
    """A page of the run's transitions in order; `format=csv`: all of them, streamed."""
    get_or_404(session, Run, run_id, "run")
    if format == "csv":
        return StreamingResponse(
            transitions_csv(request.app.state.session_factory, run_id),
            media_type="text/csv",
            headers={"Content-Disposition": f'attachment; filename="run_{run_id}_transitions.csv"'},
        )
    total, rows = queries.page(session, queries.transitions_in_order(run_id), **paged.window)
    return paged.page([TransitionOut.model_validate(r, from_attributes=True) for r in rows], total)


@router.get("/{run_id:id}/frames", responses=errors(404))
def read_frames(run_id: IdPath, session: SessionDep, paged: FramesPaging) -> Page[FrameOut]:
    get_or_404(session, Run, run_id, "run")
    total, rows = queries.page(session, queries.frames_in_order(run_id), **paged.window)
    items = [
        FrameOut(
            index=row.index,
            t=row.t,
            h=row.h,
            ball=None if row.ball_x is None else (row.ball_x, row.ball_y),
            patch=None if row.patch_x is None else (row.patch_x, row.patch_y),
            ok=row.ok,
            targets=(row.target_1, row.target_2),
            revolution=row.revolution,
            video_pts=row.video_pts,
        )
        for row in rows
    ]
    return paged.page(items, total)


@router.get(
    "/{run_id:id}/video",
    response_class=FileResponse,
    responses={200: {"content": {MEDIA_TYPE: {}}, "description": "the run's video"}, **errors(404)},
)
def read_video(run_id: IdPath, session: SessionDep, settings: SettingsDep) -> FileResponse:
    """The run's camera frames as an MP4 (H.264; byte ranges, so a player seeks): frame row k
    is shown at its `video_pts` × `video.frame_period_s`. 404 while it is still being written,
    or when there is none here."""
    get_or_404(session, Run, run_id, "run")
    try:
        _, path = run_video(session, run_id, settings.video_dir)
    except VideoUnavailable as error:
        raise HTTPException(404, str(error)) from None
    return FileResponse(
        path,
        media_type=MEDIA_TYPE,
        filename=f"run_{run_id}.mp4",
        content_disposition_type="inline",
    )


@router.get(
    "/{run_id:id}/mcap",
    response_class=FileResponse,
    responses={
        200: {"content": {"application/octet-stream": {}}, "description": "the run as MCAP"},
        **errors(404),
    },
)
def download_mcap(run_id: IdPath, session: SessionDep, settings: SettingsDep) -> FileResponse:
    """The run as an MCAP file for Foxglove (docs/foxglove.md): camera, detections, H, H̄,
    actions, servo targets and provenance on one timeline."""
    get_or_404(session, Run, run_id, "run")
    scratch = Path(tempfile.mkdtemp(prefix="gyre-mcap-"))
    path = scratch / f"run_{run_id}.mcap"
    try:
        export_mcap(session, run_id, path, settings.video_dir)
    except BaseException:
        _remove(scratch)
        raise
    return FileResponse(
        path,
        media_type="application/octet-stream",
        filename=path.name,
        background=BackgroundTask(_remove, scratch),
    )


def _remove(scratch: Path) -> None:
    shutil.rmtree(scratch, ignore_errors=True)
