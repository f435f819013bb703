"""Experiments: the paper's experiment as a server-side job; start one, follow it, cancel it."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.deps import ExperimentsDep, IdPath, SessionDep
from app.api.errors import errors
from app.api.experiment_schemas import ExperimentIn, ExperimentOut, ExperimentSummaryOut
from app.api.paging import Page, paging
from app.service.experiments import ExperimentRequest, experiment_page, experiment_state

router = APIRouter(prefix="/experiments", tags=["experiments"])
ExperimentsPaging = paging(default=10, maximum=100)


@router.post("", status_code=202, responses=errors(409))
async def start_experiment(body: ExperimentIn, experiments: ExperimentsDep) -> ExperimentOut:
    """Start the experiment and answer at once; follow it at GET /api/experiments/{id}. 409
    while another one runs, and on a real rig (it simulates the rig)."""
    state = await experiments.start(ExperimentRequest(seed=body.seed, size=body.size))
    return ExperimentOut.of(state)


@router.get("")
def list_experiments(session: SessionDep, paged: ExperimentsPaging) -> Page[ExperimentSummaryOut]:
    """Newest first, every rig's; without results (GET one for them)."""
    total, states = experiment_page(session, **paged.window)
    return paged.page([ExperimentSummaryOut.of(state) for state in states], total)


@router.get("/{experiment_id:id}", responses=errors(404))
def read_experiment(experiment_id: IdPath, session: SessionDep) -> ExperimentOut:
    return ExperimentOut.of(experiment_state(session, experiment_id))


@router.post("/{experiment_id:id}/cancel", responses=errors(404, 409))
async def cancel_experiment(experiment_id: IdPath, experiments: ExperimentsDep) -> ExperimentOut:
    """End the running experiment; what it stored (models, policies, results so far) stays."""
    return ExperimentOut.of(await experiments.cancel(experiment_id))
