"""Pruning a long-lived lab database: frames are the big table (8 rows per revolution) and videos
the big files, and a fit needs only the transitions, so old runs' frames and videos can go while
their transitions stay."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import timedelta
from pathlib import Path

from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from app.storage.models import FrameRow, Run, utc_now
from app.storage.video_files import forget_videos, videos_being_written

# A century, older than any run; a far larger age (10⁶ days) has no date to cut off at.
MAX_AGE_DAYS = 36_525


@dataclass(frozen=True)
class Pruned:
    """What a prune deleted: rows in the caller's transaction, and the video files that no row
    names any more, to remove once it is committed (app.storage.video_files.remove_files)."""

    runs: int
    frames: int
    videos: list[Path]


def prune_frames(session: Session, older_than_days: float, video_dir: Path) -> Pruned:
    """Delete the frames and the videos of runs that ended more than `older_than_days` ago; a
    running run, or one whose video is still being written, is never touched (the encoder would
    make its file after its row is gone). The caller commits, then removes `Pruned.videos`."""
    if not 0 <= older_than_days <= MAX_AGE_DAYS:
        raise ValueError(f"older_than_days must be from 0 to {MAX_AGE_DAYS}, got {older_than_days}")
    cutoff = utc_now() - timedelta(days=older_than_days)
    old_runs = select(Run.id).where(
        Run.status != "running", Run.ended_at < cutoff, Run.id.not_in(videos_being_written())
    )
    run_ids = list(session.scalars(old_runs))
    if not run_ids:
        return Pruned(0, 0, [])
    result = session.execute(delete(FrameRow).where(FrameRow.run_id.in_(run_ids)))
    return Pruned(len(run_ids), result.rowcount, forget_videos(session, run_ids, video_dir))
