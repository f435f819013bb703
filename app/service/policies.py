"""Policies as the rig runs them: a stored policy decoded once into a typed spec, and making one
the rig's active policy."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from sqlalchemy.orm import Session

from app.control.programs import ACTION_NAMES
from app.learning.fit import FittedModel
from app.learning.policies import ConstantPolicy, Policy, ThresholdPolicy
from app.service.errors import Conflict, NotFound
from app.service.rig_service import RigService, StateOf
from app.service.runs import control_run
from app.storage.models import ModelRow, PolicyRow
from app.storage.policies import mark_active
from app.vision.features import RevolutionFeatures


@dataclass(frozen=True)
class PolicySpec:
    """A stored policy as the loop runs it: its decision rule and, for a model's, the state of a
    revolution (the live trace labels each with it). Its row's `params` are read only here."""

    id: int
    label: str
    rule: Policy
    state_of: StateOf | None = None

    @classmethod
    def of(cls, row: PolicyRow) -> PolicySpec:
        params = row.params
        if row.kind == "constant":
            return cls(row.id, row.label, ConstantPolicy(ACTION_NAMES.index(params["action"])))
        if row.kind == "threshold":
            return cls(row.id, row.label, ThresholdPolicy(params["theta"]))
        model = FittedModel.from_dict(row.model.fit)

        def state_of(features: RevolutionFeatures) -> int:
            return model.state_of(np.array(features.vector(model.features)))

        return cls(row.id, row.label, model.policy(), state_of)


def create_model_policy(session: Session, rig: RigService, model_id: int) -> PolicyRow:
    """A policy that runs the model (`FittedModel.policy`), of a model fitted on any rigs' runs;
    its params say which rule that is."""
    model = session.get(ModelRow, model_id)
    if model is None:
        raise NotFound(f"model {model_id} not found")
    infinite = model.fit["theta"] == "inf"
    if infinite:
        rule = "a1 everywhere"
    elif model.theta is not None:
        rule = f"θ = {model.theta:.2f} px"
    else:
        rule = "state table (no single threshold)"
    params = {"theta": model.theta, "theta_is_infinite": infinite}
    label = f"model {model.id}: {rule}"
    return _stored(
        session, rig, PolicyRow(kind="model", params=params, model_id=model.id, label=label)
    )


def create_threshold_policy(session: Session, rig: RigService, theta: float) -> PolicyRow:
    """a1 below θ, a0 at or above it."""
    row = PolicyRow(kind="threshold", params={"theta": theta}, label=f"threshold θ = {theta:g} px")
    return _stored(session, rig, row)


def create_constant_policy(session: Session, rig: RigService, action: str) -> PolicyRow:
    row = PolicyRow(kind="constant", params={"action": action}, label=f"constant {action}")
    return _stored(session, rig, row)


def _stored(session: Session, rig: RigService, row: PolicyRow) -> PolicyRow:
    """The new policy, filed under this server's rig."""
    row.rig = rig.rig_name
    session.add(row)
    session.commit()
    return row


def own_policy(session: Session, rig: RigService, policy_id: int) -> PolicyRow:
    """A policy of this server's rig: others' are shown, but only their own server runs them."""
    row = session.get(PolicyRow, policy_id)
    if row is None:
        raise NotFound(f"policy {policy_id} not found")
    if row.rig != rig.rig_name:
        raise Conflict(
            f"policy {policy_id} belongs to rig {row.rig!r}; this server drives {rig.rig_name!r}"
        )
    return row


def activate(session: Session, rig: RigService, policy: PolicySpec) -> None:
    """Make the policy its rig's active one, stored and in memory; a control run of another
    policy going on switches to it at the next revolution, without a hold."""
    current = rig.run
    if current is not None and current.kind == "control" and current.policy_id != policy.id:
        rig.switch_control(session, *control_run(policy))
    mark_active(session, rig.rig_name, policy.id)
    session.commit()
    rig.active_policy_id = policy.id
