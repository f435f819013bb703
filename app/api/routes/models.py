"""Models: fit the paper's MDP to recorded runs in a worker process; list and read fits."""

from __future__ import annotations

from dataclasses import asdict
from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Query

from app.api.deps import FitsDep, IdPath, SessionDep, unprocessable
from app.api.errors import ErrorOut, errors
from app.api.paging import Page, paging, rig_filter
from app.api.schemas import (
    FitJobOut,
    ModelIn,
    ModelOut,
    RegionsOut,
    RegionsQuery,
)
from app.service import catalog
from app.service.errors import Invalid
from app.service.fit_jobs import FitJob
from app.service.fits import (
    FitError,
    FitQueueFull,
    FitRefused,
    FitRequest,
    FitService,
    RunsNotFound,
)
from app.service.regions import model_regions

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
    return ModelOut.of(await fits.model(model_id))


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
    rig: rig_filter("only models fitted on this rig's runs") = None,
) -> Page[ModelOut]:
    """Newest first (`rig`: those fitted on runs of that rig, among others)."""
    total, models = catalog.models(session, rig, **paged.window)
    return paged.page([ModelOut.of(model) for model in models], total)


@router.get("/{model_id:id}", responses=errors(404))
def read_model(model_id: IdPath, session: SessionDep) -> ModelOut:
    return ModelOut.of(catalog.model(session, model_id))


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
    try:
        regions = model_regions(session, model_id, **grid.model_dump())
    except Invalid as error:
        raise unprocessable(error.field, error.message, where="query") from None
    return RegionsOut(x_column=grid.x, y_column=grid.y, **asdict(regions))
