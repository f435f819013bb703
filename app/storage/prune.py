"""Pruning a long-lived lab database: frames are the big table (8 rows per revolution), and a
fit needs only the transitions, so old runs' frames can go while their transitions stay."""

from __future__ import annotations

from datetime import timedelta

from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from app.storage.models import FrameRow, Run, utc_now


def prune_frames(session: Session, older_than_days: float) -> tuple[int, int]:
    """Delete the frames of runs that ended more than `older_than_days` ago; a running run is
    never touched. Returns (runs pruned, frames deleted); the caller commits."""
    if older_than_days < 0:
        raise ValueError(f"older_than_days must be >= 0, got {older_than_days}")
    cutoff = utc_now() - timedelta(days=older_than_days)
    old_runs = select(Run.id).where(Run.status != "running", Run.ended_at < cutoff)
    run_ids = list(session.scalars(old_runs))
    if not run_ids:
        return 0, 0
    result = session.execute(delete(FrameRow).where(FrameRow.run_id.in_(run_ids)))
    return len(run_ids), result.rowcount
