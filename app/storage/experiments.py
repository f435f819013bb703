"""The experiments a server ran: those a previous process left running are ended as failed."""

from __future__ import annotations

from sqlalchemy import update
from sqlalchemy.orm import Session

from app.storage.models import ExperimentRow, utc_now

# What an experiment that outlived its server says: its worker process died with it.
SERVER_STOPPED = "the server stopped during the experiment (its worker process with it)"


def end_interrupted_experiments(session: Session, rig: str) -> int:
    """Mark the rig's experiments left "running" by a previous process failed; how many.

    Only the holder of the rig's lease may call this: no other server is running them."""
    result = session.execute(
        update(ExperimentRow)
        .where(ExperimentRow.rig == rig, ExperimentRow.status == "running")
        .values(status="failed", error=SERVER_STOPPED, ended_at=utc_now())
    )
    return result.rowcount
