"""Policies: create them from a model, a threshold or a constant action; activate one."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.deps import IdPath, RigDep, SessionDep
from app.api.errors import errors
from app.api.paging import Page, paging
from app.api.schemas import ModelPolicyIn, PolicyIn, PolicyOut, ThresholdPolicyIn
from app.service import catalog, policies

router = APIRouter(prefix="/policies", tags=["policies"])
PoliciesPaging = paging(default=100, maximum=1000)


@router.get("")
def list_policies(session: SessionDep, paged: PoliciesPaging) -> Page[PolicyOut]:
    """Newest first."""
    total, stored = catalog.policies(session, **paged.window)
    return paged.page([PolicyOut.of(policy) for policy in stored], total)


@router.post("", status_code=201, responses=errors(404))
def create_policy(body: PolicyIn, session: SessionDep, rig: RigDep) -> PolicyOut:
    """A policy for this server's rig (a model fitted on any rigs' runs may become one)."""
    if isinstance(body, ModelPolicyIn):
        policy = policies.create_model_policy(session, rig, body.model_id)
    elif isinstance(body, ThresholdPolicyIn):
        policy = policies.create_threshold_policy(session, rig, body.theta)
    else:
        policy = policies.create_constant_policy(session, rig, body.action)
    return PolicyOut.of(policy)


@router.post("/{policy_id:id}/activate", responses=errors(404, 409))
def activate_policy(policy_id: IdPath, session: SessionDep, rig: RigDep) -> PolicyOut:
    """Make the policy its rig's active one; a control run going on switches to it at once."""
    return PolicyOut.of(policies.activate(session, rig, policy_id))
