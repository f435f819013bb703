"""Models: fit the paper's MDP to recorded runs in a worker process; list and read fits."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Query
from sqlalchemy import select

from app.api.deps import FitsDep, IdPath, SessionDep, get_or_404, unprocessable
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
from app.learning.fit import SeedModel
from app.learning.jsonable import finite_or_none
from app.learning.regions import policy_regions
from app.service.fit_jobs import FitJob
from app.service.fits import (
    FitError,
    FitQueueFull,
    FitRefused,
    FitRequest,
    FitService,
    RunsNotFound,
)
from app.storage import queries
from app.storage.models import ModelRow

router = APIRouter(prefix="/models", tags=["models"])
FIT_ERRORS: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorOut, "description": "a run is not found"},
    422: {"model": ErrorOut, "description": "the fit cannot be made from these runs (named field)"},
    429: {
        "model": ErrorOut,
        "description": "GYRE_MAX_QUEUED_FITS fits are waiting already",
        "headers": {
            "Retry-After": {
                "description": "seconds until a place in the queue is likely free",
                "schema": {"type": "integer", "minimum": 1},
            }
        },
    },
    503: {
        "model": ErrorOut,
        "description": "the fit worker died during the fit (it was restarted), or the server stops",
    },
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


def fit_request(body: ModelIn) -> FitRequest:
    return FitRequest(
        run_ids=tuple(body.run_ids),
        alpha=body.alpha,
        n_states=body.n_states,
        method=body.method,
        seeds=tuple(body.seeds),
        features=tuple(body.features),
    )


async def submit(fits: FitService, body: ModelIn) -> FitJob:
    """The fit's job, new or joined; a refused fit as its HTTP error."""
    try:
        return await fits.submit(fit_request(body))
    except FitError as error:
        raise http_error(error) from None


def http_error(error: FitError) -> HTTPException:
    """A fit's service error as its status: 404, 422 naming the field, 429, or 503."""
    if isinstance(error, RunsNotFound):
        return HTTPException(404, str(error))
    if isinstance(error, FitRefused):
        return unprocessable(error.field, error.message)
    if isinstance(error, FitQueueFull):
        return HTTPException(429, str(error), headers={"Retry-After": str(error.retry_after_s)})
    return HTTPException(503, str(error))


@router.post("", status_code=201, responses=FIT_ERRORS)
async def create_model(body: ModelIn, fits: FitsDep) -> ModelOut:
    """Fit and answer with the model once it is stored, after the fits queued before it; an
    identical fit (same request, same transitions) answers with the same model. The fit's
    stages also go to WS /api/live as a fit job."""
    job = await submit(fits, body)
    try:
        model_id = await fits.model_id(job.id)
    except FitError as error:
        raise http_error(error) from None
    return model_out(await fits.model(model_id))


@router.post("/jobs", status_code=202, responses=FIT_ERRORS)
async def start_fit_job(body: ModelIn, fits: FitsDep) -> FitJobOut:
    """Queue a fit and answer at once with its job (an identical fit's, if there is one); follow
    it at GET /api/models/jobs/{id} or by the `fit` messages of WS /api/live. Missing runs and a
    full queue are refused here, a failed fit in the job."""
    return FitJobOut.of(await submit(fits, body))


@router.get("/jobs/{job_id:id}", responses=errors(404))  # unknown, or forgotten
async def read_fit_job(job_id: IdPath, fits: FitsDep) -> FitJobOut:
    job = fits.job(job_id)
    if job is None:
        raise HTTPException(404, f"fit job {job_id} not found")
    return FitJobOut.of(job)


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
