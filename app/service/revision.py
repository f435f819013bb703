"""Offline re-vision: a run's video seen again with other vision thresholds, stored as a derived
run whose frames and transitions are recomputed from the images, and which fits like any run.

What is recomputed is what the camera's images decide: each frame's detection, each revolution's
features and validity, the settle holds' H̄. What the rig did stays as recorded: the actions, the
costs, the servo targets, the times. The first transition's start is seen again from the video's
lead-in (the revolution before it); a run whose video has none keeps its recorded start. A frame
not in the video (dropped by an encoder that fell behind) is not measured in the derived run.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from sqlalchemy import insert, select
from sqlalchemy.orm import Session

from app.control.programs import ACTION_NAMES
from app.service import catalog
from app.service.errors import Conflict, NotFound
from app.service.run_state import RunState
from app.storage import transition_blocks
from app.storage.models import FrameRow, Run, TransitionRow, VideoRow
from app.storage.provenance import code_version
from app.storage.recorder import feature_list
from app.storage.video_files import VideoUnavailable, run_video
from app.vision.detect import Detection, detect
from app.vision.features import FEATURE_NAMES, RevolutionFeatures, revolution_features
from app.vision.thresholds import VisionThresholds

NOT_IN_VIDEO = Detection(None, None, None, ok=False, reason="not in the video")
# The run's columns a derived run copies: what the rig did and when.
COPIED = (
    "rig",
    "kind",
    "status",
    "schedule",
    "params",
    "policy_id",
    "alpha",
    "started_at",
    "ended_at",
    "revolutions_done",
    "revolutions_planned",
    "reason",
)


def recorded_thresholds(run: Run) -> VisionThresholds:
    """The thresholds the run was recorded with (its provenance); the defaults for a run that
    does not say."""
    recorded = (run.provenance or {}).get("thresholds")
    try:
        return VisionThresholds.model_validate(recorded)
    except ValueError:
        return VisionThresholds()


def revise_run(
    session: Session, run_id: int, change: Mapping[str, int], video_dir: Path
) -> RunState:
    """Store and return the run `run_id` seen again with its recorded thresholds changed by
    `change` (VisionThresholds fields). NotFound for no such run; Conflict for a run still
    recording, without a readable video, or without revolutions."""
    source = session.get(Run, run_id)
    if source is None:
        raise NotFound(f"run {run_id} not found")
    if source.status == "running":
        raise Conflict(f"run {run_id} is still recording; re-vision it once it has ended")
    try:
        video, path = run_video(session, run_id, video_dir)
    except VideoUnavailable as error:
        raise Conflict(str(error)) from None
    before = recorded_thresholds(source)
    thresholds = VisionThresholds.model_validate(before.model_dump() | dict(change))
    frames = session.scalars(
        select(FrameRow).where(FrameRow.run_id == run_id).order_by(FrameRow.index)
    ).all()
    transitions = session.scalars(
        select(TransitionRow).where(TransitionRow.run_id == run_id).order_by(TransitionRow.index)
    ).all()
    if not transitions or not frames:
        raise Conflict(f"run {run_id} has no recorded revolutions (or its frames were pruned)")
    from app.storage.video import VideoError, read_video  # PyAV: see app.service's docstring

    try:
        seen = {
            pts: detect(image, thresholds) for pts, image in read_video(path, video.frame_period_s)
        }
    except VideoError as error:
        raise Conflict(f"run {run_id}'s video cannot be read: {error}") from None
    derived = Run(
        **{column: getattr(source, column) for column in COPIED},
        feature_names=list(FEATURE_NAMES),
        provenance=(source.provenance or {})
        | {
            "thresholds": thresholds.model_dump(),
            "revision": {
                "source_run_id": run_id,
                "source_thresholds": before.model_dump(),
                "thresholds": thresholds.model_dump(),
                "video": video.path,
                "frames_not_in_video": sum(frame.video_pts not in seen for frame in frames),
                "gyre": code_version(),
            },
        },
    )
    derived.settle_h_bars, first_start = _lead_in(source, video, transitions[0], frames, seen)
    session.add(derived)
    session.flush()
    detections = {frame.index: seen.get(frame.video_pts, NOT_IN_VIDEO) for frame in frames}
    session.execute(
        insert(FrameRow),
        [_frame_row(derived.id, frame, detections[frame.index]) for frame in frames],
    )
    session.execute(
        insert(TransitionRow),
        _transition_rows(derived.id, transitions, frames, detections, first_start),
    )
    transition_blocks.seal_runs(session, [derived.id])
    session.add(_shared_video(derived.id, video))
    session.commit()
    return catalog.run(session, derived.id)


def _lead_in(
    source: Run,
    video: VideoRow,
    first: TransitionRow,
    frames: list[FrameRow],
    seen: Mapping[int, Detection],
) -> tuple[list[float | None], RevolutionFeatures | None]:
    """The settle holds' H̄ and the first transition's start, seen again in the video's lead-in:
    its revolutions before the first row (the holds, or the one revolution before)."""
    per_revolution = sum(frame.revolution == frames[0].revolution for frame in frames)
    revolutions = video.lead_in_frames // per_revolution
    if revolutions == 0:
        return list(source.settle_h_bars), None
    names = source.feature_names
    action = first.start_features[names.index("prev_action")] if "prev_action" in names else 0
    held = [
        revolution_features(
            [
                seen.get(pts, NOT_IN_VIDEO)
                for pts in range(k * per_revolution, (k + 1) * per_revolution)
            ],
            int(action if action is not None else 0),
        )
        for k in range(revolutions)
    ]
    settle = (
        [f.h_bar if f.valid else None for f in held]
        if len(source.settle_h_bars) == revolutions
        else list(source.settle_h_bars)
    )
    return settle, held[-1]


def _frame_row(run_id: int, frame: FrameRow, detection: Detection) -> dict[str, Any]:
    ball, patch = detection.ball_px, detection.patch_px
    return {
        "run_id": run_id,
        "index": frame.index,
        "revolution": frame.revolution,
        "t": frame.t,
        "h": detection.h_px,
        "ball_x": None if ball is None else ball[0],
        "ball_y": None if ball is None else ball[1],
        "patch_x": None if patch is None else patch[0],
        "patch_y": None if patch is None else patch[1],
        "ok": detection.ok,
        "target_1": frame.target_1,
        "target_2": frame.target_2,
        "video_pts": frame.video_pts,
    }


def _transition_rows(
    run_id: int,
    transitions: list[TransitionRow],
    frames: list[FrameRow],
    detections: Mapping[int, Detection],
    first_start: RevolutionFeatures | None,
) -> list[dict[str, Any]]:
    """Each revolution's features from its frames' new detections; a transition starts where
    the revolution before it ended (the first: the lead-in's, or as recorded)."""
    by_revolution: dict[int, list[Detection]] = {}
    for frame in frames:
        by_revolution.setdefault(frame.revolution, []).append(detections[frame.index])
    rows, previous = [], {}
    for transition in transitions:
        features = revolution_features(
            by_revolution.get(transition.index, [NOT_IN_VIDEO]),
            ACTION_NAMES.index(transition.action),
        )
        previous[transition.index] = features
        start = previous.get(transition.index - 1, first_start if transition.index == 0 else None)
        start_values = (
            {"start_h_bar": transition.start_h_bar, "start_features": transition.start_features}
            if start is None
            else {"start_h_bar": _h_bar(start), "start_features": feature_list(start)}
        )
        start_valid = transition.start_h_bar is not None if start is None else start.valid
        rows.append(
            {
                "run_id": run_id,
                "index": transition.index,
                "action": transition.action,
                "cost": transition.cost,
                **start_values,
                "h_bar": _h_bar(features),
                "features": feature_list(features),
                "valid": start_valid and features.valid,
            }
        )
    return rows


def _h_bar(features: RevolutionFeatures) -> float | None:
    return features.h_bar if features.valid else None


def _shared_video(run_id: int, video: VideoRow) -> VideoRow:
    """The derived run's video: its source's file, which it shares."""
    columns = {column.key: getattr(video, column.key) for column in VideoRow.__table__.columns}
    return VideoRow(**(columns | {"run_id": run_id}))
