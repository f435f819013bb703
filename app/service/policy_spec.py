"""A stored policy as the rig runs it: decoded once into a typed spec, and only this server's
rig's policies."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from sqlalchemy.orm import Session

from app.control.programs import ACTION_NAMES
from app.learning.fit import FittedModel
from app.learning.policies import ConstantPolicy, Policy, ThresholdPolicy
from app.service.errors import Conflict, NotFound
from app.service.live_run import StateOf
from app.service.rig_service import RigService
from app.storage.models import PolicyRow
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


def own_policy(session: Session, rig: RigService, policy_id: int) -> PolicySpec:
    """A policy of this server's rig: others' are shown, but only their own server runs them."""
    row = session.get(PolicyRow, policy_id)
    if row is None:
        raise NotFound(f"policy {policy_id} not found")
    if row.rig != rig.rig_name:
        raise Conflict(
            f"policy {policy_id} belongs to rig {row.rig!r}; this server drives {rig.rig_name!r}"
        )
    return PolicySpec.of(row)
