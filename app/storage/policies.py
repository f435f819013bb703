"""Which of a rig's stored policies is its active one."""

from __future__ import annotations

from sqlalchemy import select, update
from sqlalchemy.orm import Session

from app.storage.models import PolicyRow


def active_policy_id(session: Session, rig: str) -> int | None:
    return session.scalar(select(PolicyRow.id).where(PolicyRow.rig == rig, PolicyRow.active))


def mark_active(session: Session, rig: str, policy_id: int) -> None:
    """Flag the policy as the rig's active one and no other of the rig's; the caller commits."""
    session.execute(
        update(PolicyRow)
        .where(PolicyRow.rig == rig)
        .values(active=PolicyRow.id == policy_id)
        .execution_options(synchronize_session="fetch")
    )
