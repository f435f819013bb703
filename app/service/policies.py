"""Policies: creating one for this server's rig from a model, a threshold or a constant action,
and making one the rig's active policy."""

from __future__ import annotations

from sqlalchemy.orm import Session

from app.service.errors import NotFound
from app.service.policy_spec import own_policy
from app.service.rig_service import RigService
from app.service.runs import control_run
from app.service.stored import StoredPolicy
from app.storage.models import ModelRow, PolicyRow
from app.storage.policies import mark_active


def create_model_policy(session: Session, rig: RigService, model_id: int) -> StoredPolicy:
    """A policy that runs the model (`FittedModel.policy`), of a model fitted on any rigs' runs."""
    model = session.get(ModelRow, model_id)
    if model is None:
        raise NotFound(f"model {model_id} not found")
    return _stored(session, rig, model_policy(model))


def model_policy(model: ModelRow) -> PolicyRow:
    """The policy row of a stored model, for no rig yet; its params say which rule that is."""
    infinite = model.fit["theta"] == "inf"
    if infinite:
        rule = "a1 everywhere"
    elif model.theta is not None:
        rule = f"θ = {model.theta:.2f} px"
    else:
        rule = "state table (no single threshold)"
    params = {"theta": model.theta, "theta_is_infinite": infinite}
    label = f"model {model.id}: {rule}"
    return PolicyRow(kind="model", params=params, model_id=model.id, label=label)


def create_threshold_policy(session: Session, rig: RigService, theta: float) -> StoredPolicy:
    """a1 below θ, a0 at or above it."""
    row = PolicyRow(kind="threshold", params={"theta": theta}, label=f"threshold θ = {theta:g} px")
    return _stored(session, rig, row)


def create_constant_policy(session: Session, rig: RigService, action: str) -> StoredPolicy:
    row = PolicyRow(kind="constant", params={"action": action}, label=f"constant {action}")
    return _stored(session, rig, row)


def _stored(session: Session, rig: RigService, row: PolicyRow) -> StoredPolicy:
    """The new policy, filed under this server's rig."""
    row.rig = rig.rig_name
    session.add(row)
    session.commit()
    return StoredPolicy.of(row)


def activate(session: Session, rig: RigService, policy_id: int) -> StoredPolicy:
    """Make this rig's policy its active one, stored and in memory; a control run of another
    policy going on switches to it at the next revolution, without a hold."""
    policy = own_policy(session, rig, policy_id)
    current = rig.run
    if current is not None and current.kind == "control" and current.policy_id != policy.id:
        rig.switch_control(session, *control_run(policy))
    mark_active(session, rig.rig_name, policy.id)
    session.commit()
    rig.active_policy_id = policy.id
    return StoredPolicy.of(session.get(PolicyRow, policy.id))
