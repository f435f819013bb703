"""The runs' video files as the database knows them: finding a run's, and letting runs' go.

A file may be shared (a re-visioned run sees its source's images), so a file is removed only
once no row names it; the rows go in the caller's transaction and the files after its commit,
so that no row is ever left naming a file that is gone.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Sequence
from pathlib import Path

from sqlalchemy import Select, delete, select
from sqlalchemy.orm import Session

from app.storage.models import VideoRow
from app.storage.video_layout import video_path

log = logging.getLogger(__name__)
# A video row's status while the encoder may still make or write its file: a run with one is
# neither deleted nor pruned (the file would be made after the row naming it was gone).
BEING_WRITTEN = "recording"
# A video that ended so has no images to show.
NO_IMAGES = ("empty",)


class VideoUnavailable(LookupError):
    """The run has no video to read here; the message says why."""


def videos_being_written() -> Select[tuple[int]]:
    """The ids of the runs whose video is still being written."""
    return select(VideoRow.run_id).where(VideoRow.status == BEING_WRITTEN)


def run_video(session: Session, run_id: int, root: Path) -> tuple[VideoRow, Path]:
    """The run's video row and its file in the video directory `root`; VideoUnavailable if it
    has none, it holds no frame, or the file is not on this machine."""
    video = session.get(VideoRow, run_id)
    if video is None:
        raise VideoUnavailable(
            f"run {run_id} has no video (recorded with GYRE_VIDEO=off, before videos were kept, "
            "or pruned)"
        )
    if video.status in NO_IMAGES:
        raise VideoUnavailable(f"run {run_id}'s video holds no frame")
    if video.status == BEING_WRITTEN:
        raise VideoUnavailable(f"run {run_id}'s video is still being written; try again soon")
    try:
        path = video_path(root, video.path)
    except ValueError as error:
        raise VideoUnavailable(str(error)) from None
    if not path.is_file():
        raise VideoUnavailable(
            f"run {run_id}'s video {video.path} is not in this server's video directory "
            "(recorded by another machine, or removed)"
        )
    return video, path


def forget_videos(session: Session, run_ids: Sequence[int], root: Path) -> list[Path]:
    """Delete the runs' video rows; the files no other row names, to remove after the commit
    (`remove_files`)."""
    names = set(session.scalars(select(VideoRow.path).where(VideoRow.run_id.in_(run_ids))))
    if not names:
        return []
    session.execute(delete(VideoRow).where(VideoRow.run_id.in_(run_ids)))
    shared = set(session.scalars(select(VideoRow.path).where(VideoRow.path.in_(names))))
    files = []
    for name in sorted(names - shared):
        try:
            files.append(video_path(root, name))
        except ValueError:
            log.warning("video %r is outside %s: not removed", name, root)
    return files


def remove_files(files: Iterable[Path]) -> tuple[int, int]:
    """Remove the files (those already gone are skipped); (files removed, bytes freed)."""
    removed = freed = 0
    for path in files:
        try:
            size = path.stat().st_size
            path.unlink()
        except FileNotFoundError:
            continue
        except OSError as error:
            log.warning("could not remove video %s: %s", path, error)
            continue
        removed += 1
        freed += size
    return removed, freed
