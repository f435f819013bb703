"""Policies: create them from a model, a threshold or a constant action; activate one."""

from __future__ import annotations

from fastapi import APIRouter
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.api.deps import IdPath, RigDep, SessionDep
from app.api.errors import errors
from app.api.paging import Page, paging
from app.api.schemas import ModelPolicyIn, PolicyIn, PolicyOut, ThresholdPolicyIn
from app.service import policies
from app.service.policies import PolicySpec, activate, own_policy
from app.service.rig_service import RigService
from app.storage import queries
from app.storage.models import PolicyRow

router = APIRouter(prefix="/policies", tags=["policies"])
PoliciesPaging = paging(default=100, maximum=1000)


def new_policy(session: Session, rig: RigService, body: PolicyIn) -> PolicyRow:
    """The stored policy of a request."""
    if isinstance(body, ModelPolicyIn):
        return policies.create_model_policy(session, rig, body.model_id)
    if isinstance(body, ThresholdPolicyIn):
        return policies.create_threshold_policy(session, rig, body.theta)
    return policies.create_constant_policy(session, rig, body.action)


@router.get("")
def list_policies(session: SessionDep, paged: PoliciesPaging) -> Page[PolicyOut]:
    """Newest first."""
    statement = select(PolicyRow).order_by(PolicyRow.id.desc())
    total, rows = queries.page(session, statement, **paged.window)
    return paged.page([PolicyOut.model_validate(r, from_attributes=True) for r in rows], total)


@router.post("", status_code=201, responses=errors(404))
def create_policy(body: PolicyIn, session: SessionDep, rig: RigDep) -> PolicyOut:
    """A policy for this server's rig (a model fitted on any rigs' runs may become one)."""
    row = new_policy(session, rig, body)
    return PolicyOut.model_validate(row, from_attributes=True)


@router.post("/{policy_id:id}/activate", responses=errors(404, 409))
def activate_policy(policy_id: IdPath, session: SessionDep, rig: RigDep) -> PolicyOut:
    """Make the policy its rig's active one; a control run going on switches to it at once."""
    row = own_policy(session, rig, policy_id)
    activate(session, rig, PolicySpec.of(row))
    return PolicyOut.model_validate(row, from_attributes=True)
