"""Policies: create them from a model, a threshold or a constant action; activate one."""

from __future__ import annotations

from fastapi import APIRouter
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.api.deps import IdPath, RigDep, SessionDep, get_or_404
from app.api.errors import errors
from app.api.paging import Page, paging
from app.api.schemas import ModelPolicyIn, PolicyIn, PolicyOut, ThresholdPolicyIn
from app.service.policies import PolicySpec, activate, own_policy
from app.storage import queries
from app.storage.models import ModelRow, PolicyRow

router = APIRouter(prefix="/policies", tags=["policies"])
PoliciesPaging = paging(default=100, maximum=1000)


def model_policy(session: Session, model_id: int) -> PolicyRow:
    """A policy that runs the model (`FittedModel.policy`); its params say which rule that is."""
    model = get_or_404(session, ModelRow, model_id, "model")
    infinite = model.fit["theta"] == "inf"
    if infinite:
        rule = "a1 everywhere"
    elif model.theta is not None:
        rule = f"θ = {model.theta:.2f} px"
    else:
        rule = "state table (no single threshold)"
    params = {"theta": model.theta, "theta_is_infinite": infinite}
    return PolicyRow(
        kind="model", params=params, model_id=model.id, label=f"model {model.id}: {rule}"
    )


def new_policy(session: Session, body: PolicyIn) -> PolicyRow:
    """The policy row of a request (the caller files it under its rig)."""
    if isinstance(body, ModelPolicyIn):
        return model_policy(session, body.model_id)
    if isinstance(body, ThresholdPolicyIn):
        return PolicyRow(
            kind="threshold", params={"theta": body.theta}, label=f"threshold θ = {body.theta:g} px"
        )
    return PolicyRow(
        kind="constant", params={"action": body.action}, label=f"constant {body.action}"
    )


@router.get("")
def list_policies(session: SessionDep, paged: PoliciesPaging) -> Page[PolicyOut]:
    """Newest first."""
    statement = select(PolicyRow).order_by(PolicyRow.id.desc())
    total, rows = queries.page(session, statement, **paged.window)
    return paged.page([PolicyOut.model_validate(r, from_attributes=True) for r in rows], total)


@router.post("", status_code=201, responses=errors(404))
def create_policy(body: PolicyIn, session: SessionDep, rig: RigDep) -> PolicyOut:
    """A policy for this server's rig (a model fitted on any rigs' runs may become one)."""
    row = new_policy(session, body)
    row.rig = rig.rig_name
    session.add(row)
    session.commit()
    return PolicyOut.model_validate(row, from_attributes=True)


@router.post("/{policy_id:id}/activate", responses=errors(404, 409))
def activate_policy(policy_id: IdPath, session: SessionDep, rig: RigDep) -> PolicyOut:
    """Make the policy its rig's active one; a control run going on switches to it at once."""
    row = own_policy(session, rig, policy_id)
    activate(session, rig, PolicySpec.of(row))
    return PolicyOut.model_validate(row, from_attributes=True)
