"""Models: fit the paper's MDP to recorded runs in a worker process; list and read fits."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from functools import partial
from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Query, Request
from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker
from starlette.concurrency import run_in_threadpool

from app.api.deps import FitJobsDep, FitWorkerDep, IdPath, SessionDep, get_or_404, unprocessable
from app.api.errors import ErrorOut, errors
from app.api.paging import Page, paging
from app.api.schemas import (
    FitJobOut,
    ModelIn,
    ModelOut,
    RegionsOut,
    RegionsQuery,
    SeedModelOut,
)
from app.control.programs import ACTION_NAMES
from app.learning.errors import FitInputError
from app.learning.fit import FittedModel, SeedModel, fit_model
from app.learning.jsonable import finite_or_none
from app.learning.regions import policy_regions
from app.learning.transitions import TransitionSet
from app.progress import Progress
from app.service.fit_jobs import FitJobs
from app.service.fit_worker import FitWorker, FitWorkerCrashed
from app.storage import queries
from app.storage.models import ModelRow, Run
from app.storage.provenance import code_version, transitions_digest
from app.vision.features import MissingFeature, feature_columns

log = logging.getLogger(__name__)
router = APIRouter(prefix="/models", tags=["models"])
FIT_ERRORS: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorOut, "description": "a run is not found"},
    422: {"model": ErrorOut, "description": "the fit cannot be made from these runs (named field)"},
    503: {"model": ErrorOut, "description": "the fit worker died during the fit; it was restarted"},
}
# A stored model is up to 3.4 MB of JSON (N_s = 200, 5 seeds), so pages of models are short.
ModelsPaging = paging(default=10, maximum=20)


def model_out(row: ModelRow) -> ModelOut:
    """The stored fit (`FittedModel.to_dict`, the one model schema) with its JSON numbers."""
    per_seed = [
        SeedModelOut.model_validate(
            seed | {"gain": finite_or_none(seed["gain"]), "theta": finite_or_none(seed["theta"])}
        )
        for seed in row.fit["seed_models"]
    ]
    return ModelOut(
        id=row.id,
        created_at=row.created_at,
        run_ids=row.run_ids,
        rigs=row.rigs,
        provenance=row.provenance,
        alpha=row.alpha,
        n_states=row.n_states,
        method=row.method,
        features=row.fit.get("features", ["h_bar"]),
        seeds=row.seeds,
        theta=row.theta,
        theta_is_infinite=row.fit["theta"] == "inf",
        r_hat=row.r_hat,
        transitions_used=row.transitions_used,
        per_seed=per_seed,
    )


def load_transitions(
    session: Session, run_ids: Sequence[int], features: Sequence[str], cap: int
) -> TransitionSet:
    """The runs' transitions with the features; 404 for a missing run, 422 for a missing feature
    or for more than `cap` transitions (Settings.max_fit_transitions)."""
    found = set(session.scalars(select(Run.id).where(Run.id.in_(run_ids))))
    missing = sorted(set(run_ids) - found)
    if missing:
        raise HTTPException(404, f"runs {missing} not found")
    total = queries.count_transitions(session, run_ids)
    if total > cap:
        raise unprocessable("run_ids", f"the runs hold {total} transitions, more than {cap}")
    try:
        return queries.transition_set(session, run_ids, features)
    except MissingFeature as error:
        raise unprocessable("features", str(error)) from None


def load_request_transitions(request: Request, session: Session, body: ModelIn) -> TransitionSet:
    cap = request.app.state.settings.max_fit_transitions
    return load_transitions(session, body.run_ids, body.features, cap)


def store_model(
    session: Session, body: ModelIn, fitted: FittedModel, provenance: dict[str, Any]
) -> ModelRow:
    row = ModelRow(
        run_ids=body.run_ids,
        rigs=queries.rigs_of(session, body.run_ids),
        alpha=body.alpha,
        n_states=body.n_states,
        method=body.method,
        seeds=body.seeds,
        transitions_used=fitted.n_transitions,
        theta=finite_or_none(fitted.theta),
        r_hat=finite_or_none(fitted.r_hat),
        fit=fitted.to_dict(),
        provenance=provenance,
    )
    session.add(row)
    session.commit()
    return row


# fit_model's parameters that are not request fields of the same name.
REQUEST_FIELD = {"transitions": "run_ids"}


async def fit_and_store(
    body: ModelIn,
    transitions: TransitionSet,
    session: Session,
    worker: FitWorker,
    progress: Progress,
) -> ModelRow:
    """Fit in the worker (its stages reported to `progress`) and store the model."""
    fit = partial(
        fit_model,
        transitions,
        body.alpha,
        body.n_states,
        body.method,
        tuple(body.seeds),
        features=feature_columns(body.features),
    )
    try:
        fitted = await worker.run(fit, progress)
    except FitInputError as error:
        raise unprocessable(REQUEST_FIELD.get(error.field, error.field), str(error)) from None
    except ValueError as error:  # the recorded data itself (say, non-finite features)
        raise unprocessable("run_ids", str(error)) from None
    except FitWorkerCrashed as error:
        raise HTTPException(503, str(error)) from None
    provenance = {
        "gyre": code_version(),
        "inputs": body.model_dump(mode="json"),
        "transitions": {"count": len(transitions), "sha256": transitions_digest(transitions)},
    }
    return await run_in_threadpool(store_model, session, body, fitted, provenance)


@router.post("", status_code=201, responses=FIT_ERRORS)
async def create_model(
    body: ModelIn, request: Request, session: SessionDep, worker: FitWorkerDep, jobs: FitJobsDep
) -> ModelOut:
    """Fit and answer with the model; the fit's stages also go to WS /api/live as a fit job."""
    transitions = await run_in_threadpool(load_request_transitions, request, session, body)
    job = jobs.create()
    try:
        row = await fit_and_store(body, transitions, session, worker, jobs.progress(job.id))
    except HTTPException as error:
        jobs.fail(job.id, error_text(error), error_field(error))
        raise
    jobs.finish(job.id, row.id)
    return model_out(row)


@router.post("/jobs", status_code=202, responses=FIT_ERRORS)
async def start_fit_job(
    body: ModelIn, request: Request, session: SessionDep, worker: FitWorkerDep, jobs: FitJobsDep
) -> FitJobOut:
    """Start a fit and answer at once with its job; follow it at GET /api/models/jobs/{id} or
    by the `fit` messages of WS /api/live. Missing runs are refused here, a failed fit in the job.
    """
    transitions = await run_in_threadpool(load_request_transitions, request, session, body)
    job = jobs.create()
    factory = request.app.state.session_factory
    jobs.keep_running(_fit_job(body, transitions, factory, worker, jobs, job.id))
    return FitJobOut.of(job)


async def _fit_job(
    body: ModelIn,
    transitions: TransitionSet,
    session_factory: sessionmaker,
    worker: FitWorker,
    jobs: FitJobs,
    job_id: int,
) -> None:
    with session_factory() as session:
        try:
            row = await fit_and_store(body, transitions, session, worker, jobs.progress(job_id))
        except HTTPException as error:
            jobs.fail(job_id, error_text(error), error_field(error))
            return
        except Exception as error:  # the job must end, whatever went wrong
            log.exception("fit job %d failed", job_id)
            jobs.fail(job_id, f"the fit failed: {error}")
            return
        jobs.finish(job_id, row.id)


@router.get("/jobs/{job_id:id}", responses=errors(404))  # unknown, or forgotten
def read_fit_job(job_id: IdPath, jobs: FitJobsDep) -> FitJobOut:
    job = jobs.get(job_id)
    if job is None:
        raise HTTPException(404, f"fit job {job_id} not found")
    return FitJobOut.of(job)


def error_text(error: HTTPException) -> str:
    """An HTTP error's detail as one line: the message, or the validation messages joined."""
    if isinstance(error.detail, list):
        return "; ".join(item["msg"] for item in error.detail)
    return str(error.detail)


def error_field(error: HTTPException) -> str | None:
    """The body field a 422 names (its first), so that the UI shows the error by that field."""
    if isinstance(error.detail, list) and error.detail:
        location = error.detail[0].get("loc", [])
        return str(location[1]) if len(location) > 1 and location[0] == "body" else None
    return None


@router.get("")
def list_models(
    session: SessionDep,
    paged: ModelsPaging,
    rig: Annotated[
        str | None, Query(max_length=64, description="only models fitted on this rig's runs")
    ] = None,
) -> Page[ModelOut]:
    """Newest first (`rig`: those fitted on runs of that rig, among others)."""
    statement = select(ModelRow).order_by(ModelRow.id.desc())
    if rig is not None:  # a JSON list: read the short column, not the fits, and pick here
        rigs = session.execute(select(ModelRow.id, ModelRow.rigs)).all()
        statement = statement.where(ModelRow.id.in_([id_ for id_, names in rigs if rig in names]))
    total, rows = queries.page(session, statement, **paged.window)
    return paged.page([model_out(row) for row in rows], total)


@router.get("/{model_id:id}", responses=errors(404))
def read_model(model_id: IdPath, session: SessionDep) -> ModelOut:
    return model_out(get_or_404(session, ModelRow, model_id, "model"))


@router.get(
    "/{model_id:id}/regions",
    responses={
        **errors(404),
        422: {"model": ErrorOut, "description": "a bad grid, or no such seed (named field)"},
    },
)
def read_regions(
    model_id: IdPath, session: SessionDep, grid: Annotated[RegionsQuery, Query()]
) -> RegionsOut:
    """One seed's states and its table's action over a grid of two feature columns: the coloured
    regions of a plot of y against x. Columns the policy reads besides x and y are held (`held`)."""
    row = get_or_404(session, ModelRow, model_id, "model")
    seeds = row.fit["seed_models"]
    if grid.seed_index >= len(seeds):
        message = f"model {model_id} has {len(seeds)} seeds"
        raise unprocessable("seed_index", message, where="query")
    seed = SeedModel.from_dict(seeds[grid.seed_index])
    if not (seed.solution.policy >= 0).any():
        message = f"seed {seed.seed} of model {model_id} has no state with an action, so no regions"
        raise unprocessable("seed_index", message, where="query")
    regions = policy_regions(
        seed,
        tuple(row.fit.get("features", ["h_bar"])),
        grid.x,
        grid.y,
        (grid.x_min, grid.x_max),
        (grid.y_min, grid.y_max),
        grid.nx,
        grid.ny,
    )
    return RegionsOut(
        x_column=grid.x,
        y_column=grid.y,
        seed=seed.seed,
        x=regions.x.tolist(),
        y=regions.y.tolist(),
        states=regions.states.tolist(),
        actions=[[ACTION_NAMES[a] for a in row_] for row_ in regions.actions.tolist()],
        reads=list(regions.reads),
        held=regions.held,
    )
