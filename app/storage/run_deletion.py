"""Deleting a run: its recorded rows go; what was learned from it stays, naming it.

A run is referenced by its transitions (and their blocks) and frames (foreign keys; its settle
H̄ are a column of its own row), by the models fitted on it (`ModelRow.run_ids`, and the
SHA-256 of the exact transitions in their provenance) and by the record of the dataset it was
imported from. The models are kept, and so are their policies, which may be running on a rig:
a model is its own audit record (counts, P, R, policy), and its `run_ids` then name runs that
are gone rather than vanish with them. An imported dataset's record forgets the run, and once
none of its runs is left the dataset may be imported again. Its video goes too, the file once
no other run (one re-visioned from it) shares it.
"""

from __future__ import annotations

from pathlib import Path

from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from app.storage.models import (
    FrameRow,
    ImportedDataset,
    Run,
    TransitionBlock,
    TransitionRow,
    VideoRow,
)
from app.storage.video_files import BEING_WRITTEN, forget_videos


class RunNotFound(LookupError):
    """No run has this id."""


class RunStillRunning(RuntimeError):
    """The run is recording (on this rig or another server's), or its video is still being
    written: deleted then, the encoder would make its file after the row that names it is gone."""


def delete_run(session: Session, run_id: int, video_dir: Path) -> list[Path]:
    """Delete the run with its transitions, frames and video in the caller's transaction;
    the video files to remove once it is committed (app.storage.video_files.remove_files)."""
    run = session.get(Run, run_id)
    if run is None:
        raise RunNotFound(f"run {run_id} not found")
    if run.status == "running":
        raise RunStillRunning(f"run {run_id} is running; stop it before deleting it")
    video = session.get(VideoRow, run_id)
    if video is not None and video.status == BEING_WRITTEN:
        raise RunStillRunning(f"run {run_id}'s video is still being written; try again soon")
    session.execute(delete(TransitionBlock).where(TransitionBlock.run_id == run_id))
    session.execute(delete(TransitionRow).where(TransitionRow.run_id == run_id))
    session.execute(delete(FrameRow).where(FrameRow.run_id == run_id))
    files = forget_videos(session, [run_id], video_dir)
    for dataset in session.scalars(select(ImportedDataset)):
        if run_id in dataset.run_ids:
            remaining = [other for other in dataset.run_ids if other != run_id]
            if remaining:
                dataset.run_ids = remaining
            else:
                session.delete(dataset)
    session.delete(run)
    return files
