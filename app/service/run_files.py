"""A run's files to send: its video as recorded, and the run written as MCAP for Foxglove
(app.storage.mcap_export) into a scratch folder the caller removes once it is sent."""

from __future__ import annotations

from pathlib import Path

from sqlalchemy.orm import Session

from app.service.errors import Conflict, NotFound
from app.service.scratch import scratch_file
from app.storage.models import Run
from app.storage.video_files import VideoUnavailable, run_video
from app.storage.video_layout import MEDIA_TYPE as MEDIA_TYPE  # the video's, for the routes


def _stored_run(session: Session, run_id: int) -> None:
    if session.get(Run, run_id) is None:
        raise NotFound(f"run {run_id} not found")


def video_file(session: Session, run_id: int, video_dir: Path) -> Path:
    """The run's video in `video_dir`; NotFound for no such run, or for a video still being
    written, holding no frame, or not on this machine (the message says which)."""
    _stored_run(session, run_id)
    try:
        _, path = run_video(session, run_id, video_dir)
    except VideoUnavailable as error:
        raise NotFound(str(error)) from None
    return path


def mcap_file(session: Session, run_id: int, video_dir: Path) -> Path:
    """The run as a new MCAP file in a scratch folder of its own (`scratch.discard` it once sent);
    NotFound for no such run, Conflict for one whose times MCAP cannot hold. Nothing is left
    behind when the export fails."""
    _stored_run(session, run_id)
    # PyAV, Foxglove: see app.service's docstring
    from app.storage.mcap_export import McapTimeError, export_mcap

    with scratch_file("gyre-mcap-", f"run_{run_id}.mcap") as path:
        try:
            export_mcap(session, run_id, path, video_dir)
        except McapTimeError as error:
            raise Conflict(str(error)) from None
    return path
