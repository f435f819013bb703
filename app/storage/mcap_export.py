"""A run as MCAP, the log file Foxglove (and ROS 2) opens: the camera's frames as compressed
images with the detected ball and patch drawn on them, H per frame, H̄ and the action per
revolution and the servo targets, each a channel of its own on one timeline, and the run's
provenance as metadata records (docs/foxglove.md).

Foxglove's well-known schemas carry the images (`foxglove.CompressedImage`, JPEG) and their
annotations (`foxglove.ImageAnnotations`); the numbers are JSON messages with a JSON Schema of
their own, which Foxglove plots by field. Written with the Foxglove SDK (`foxglove-sdk`).

A message's time is the run's start (wall clock) plus its frame's camera time since the run's
first frame; a revolution's messages are at its last frame.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import foxglove
import numpy as np
from foxglove.channels import CompressedImageChannel, ImageAnnotationsChannel
from foxglove.messages import (
    CircleAnnotation,
    Color,
    CompressedImage,
    ImageAnnotations,
    Point2,
    Timestamp,
)
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.storage.models import FrameRow, Run, TransitionRow
from app.storage.provenance import code_version
from app.storage.video import ImagesAtPts, read_video
from app.storage.video_files import VideoUnavailable, run_video
from hardware.secrets import redact, redact_json

JPEG_QUALITY = 90
BALL_RGBA = (1.0, 0.85, 0.1, 1.0)
PATCH_RGBA = (1.0, 0.3, 0.8, 1.0)
MARK_DIAMETER_PX = 6.0
CAMERA_FRAME = "camera"


def _object(title: str, properties: dict[str, Any]) -> dict[str, Any]:
    return {"title": title, "type": "object", "properties": properties}


NUMBER_OR_NULL = {"type": ["number", "null"]}
SCHEMAS = {
    "/vision/h": _object(
        "gyre.FrameH",
        {
            "index": {"type": "integer", "description": "frame number within the run"},
            "revolution": {"type": "integer"},
            "h_px": NUMBER_OR_NULL | {"description": "pixel distance ball–patch (null: not seen)"},
            "ok": {"type": "boolean", "description": "ball and patch both detected"},
        },
    ),
    "/servo/targets": _object(
        "gyre.ServoTargets",
        {
            "index": {"type": "integer"},
            "target_1_notches": {"type": "integer", "description": "127 neutral, 180/254° each"},
            "target_2_notches": {"type": "integer"},
        },
    ),
    "/h_bar": _object(
        "gyre.RevolutionHBar",
        {
            "revolution": {"type": "integer"},
            "h_bar_px": NUMBER_OR_NULL
            | {"description": "mean H over the revolution (null: invalid)"},
            "start_h_bar_px": NUMBER_OR_NULL,
            "valid": {"type": "boolean"},
        },
    ),
    "/action": _object(
        "gyre.RevolutionAction",
        {
            "revolution": {"type": "integer"},
            "action": {"type": "string", "enum": ["a0", "a1"]},
            "a1": {"type": "integer", "description": "1 while a1 drives the revolution, else 0"},
            "cost": {"type": "number", "description": "C(a), servo notches per revolution"},
        },
    ),
}
CAMERA_TOPIC = "/camera"
ANNOTATIONS_TOPIC = "/camera/detections"


@dataclass(frozen=True)
class McapExport:
    """What was written: messages per topic (topics with none are left out of the file)."""

    path: Path
    messages: dict[str, int]


def export_mcap(session: Session, run_id: int, out: Path, video_dir: Path) -> McapExport:
    """Write run `run_id` as a new MCAP file `out` (never over another), its messages in time
    order. LookupError for no such run, McapTimeError for one whose times MCAP cannot hold
    (before the file is made); the camera's channel is left out when the run's video is not
    here (`video_dir`)."""
    run = session.get(Run, run_id)
    if run is None:
        raise LookupError(f"run {run_id} not found")
    frames = session.scalars(
        select(FrameRow).where(FrameRow.run_id == run_id).order_by(FrameRow.index)
    ).all()
    transitions = {
        row.index: row
        for row in session.scalars(select(TransitionRow).where(TransitionRow.run_id == run_id))
    }
    clock = _Clock(run, frames)
    context = foxglove.Context()
    counts = dict.fromkeys([CAMERA_TOPIC, ANNOTATIONS_TOPIC, *SCHEMAS], 0)
    with foxglove.open_mcap(out, context=context) as writer:
        for name, values in _metadata(run).items():
            writer.write_metadata(name, values)
        channels = {
            topic: foxglove.Channel(topic, schema=schema, context=context)
            for topic, schema in SCHEMAS.items()
        }
        camera = CompressedImageChannel(CAMERA_TOPIC, context=context)
        annotations = ImageAnnotationsChannel(ANNOTATIONS_TOPIC, context=context)
        images = _images(session, run_id, video_dir)
        for number, frame in enumerate(frames):
            time_ns = clock.ns(frame.t)
            if (image := images.at(frame.video_pts)) is not None:
                camera.log(_jpeg(image, time_ns), log_time=time_ns)
                counts[CAMERA_TOPIC] += 1
            annotations.log(_marks(frame, time_ns), log_time=time_ns)
            channels["/vision/h"].log(
                {
                    "index": frame.index,
                    "revolution": frame.revolution,
                    "h_px": frame.h,
                    "ok": frame.ok,
                },
                log_time=time_ns,
            )
            channels["/servo/targets"].log(
                {
                    "index": frame.index,
                    "target_1_notches": frame.target_1,
                    "target_2_notches": frame.target_2,
                },
                log_time=time_ns,
            )
            counts[ANNOTATIONS_TOPIC] += 1
            counts["/vision/h"] += 1
            counts["/servo/targets"] += 1
            last = number + 1 == len(frames) or frames[number + 1].revolution != frame.revolution
            if last and (transition := transitions.get(frame.revolution)) is not None:
                _log_revolution(channels, transition, time_ns)
                counts["/h_bar"] += 1
                counts["/action"] += 1
    return McapExport(out, {topic: n for topic, n in counts.items() if n})


def _log_revolution(
    channels: dict[str, foxglove.Channel], row: TransitionRow, time_ns: int
) -> None:
    channels["/h_bar"].log(
        {
            "revolution": row.index,
            "h_bar_px": row.h_bar,
            "start_h_bar_px": row.start_h_bar,
            "valid": row.valid,
        },
        log_time=time_ns,
    )
    channels["/action"].log(
        {
            "revolution": row.index,
            "action": row.action,
            "a1": int(row.action == "a1"),
            "cost": row.cost,
        },
        log_time=time_ns,
    )


def _images(session: Session, run_id: int, video_dir: Path) -> ImagesAtPts:
    """The run's video's images by pts; none when the video is not here."""
    try:
        video, path = run_video(session, run_id, video_dir)
    except VideoUnavailable:
        return ImagesAtPts(iter(()))
    return ImagesAtPts(read_video(path, video.frame_period_s))


def _jpeg(image: np.ndarray, time_ns: int) -> CompressedImage:
    ok, jpeg = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    if not ok:
        raise RuntimeError("JPEG encoding failed")
    return CompressedImage(
        timestamp=_timestamp(time_ns), frame_id=CAMERA_FRAME, data=jpeg.tobytes(), format="jpeg"
    )


class McapTimeError(ValueError):
    """A run whose messages' times an MCAP file cannot hold; the message names the run's times."""


# An MCAP log time is nanoseconds since 1970 (unsigned 64 bits), a Foxglove timestamp's seconds
# an unsigned 32-bit number: messages from 1970 to early 2106.
LAST_NS = 2**32 * 10**9 - 1


class _Clock:
    """Camera time (s) of a run's frames → the MCAP's nanoseconds since the epoch; McapTimeError
    for a run whose frames fall outside the times MCAP holds."""

    def __init__(self, run: Run, frames: list[FrameRow]) -> None:
        started = run.started_at.timestamp()
        self.t0_s = frames[0].t if frames else 0.0
        self._start_ns = round(started * 1e9)
        if frames:
            times_s = [frame.t for frame in frames]
            if self.ns(min(times_s)) < 0 or self.ns(max(times_s)) > LAST_NS:
                raise McapTimeError(
                    f"run {run.id} cannot be written as MCAP, which holds times from 1970 to "
                    f"2106: it started_at {run.started_at.isoformat()} and its frames' t run "
                    f"from {min(times_s)} to {max(times_s)} s"
                )

    def ns(self, t_s: float) -> int:
        return self._start_ns + round((t_s - self.t0_s) * 1e9)


def _timestamp(time_ns: int) -> Timestamp:
    return Timestamp(sec=time_ns // 1_000_000_000, nsec=time_ns % 1_000_000_000)


def _marks(frame: FrameRow, time_ns: int) -> ImageAnnotations:
    """The detected ball and patch as circles on the image (none where not seen)."""
    circles = [
        CircleAnnotation(
            timestamp=_timestamp(time_ns),
            position=Point2(x=x, y=y),
            diameter=MARK_DIAMETER_PX,
            thickness=2.0,
            outline_color=Color(r=r, g=g, b=b, a=a),
        )
        for x, y, (r, g, b, a) in (
            (frame.ball_x, frame.ball_y, BALL_RGBA),
            (frame.patch_x, frame.patch_y, PATCH_RGBA),
        )
        if x is not None and y is not None
    ]
    return ImageAnnotations(circles=circles)


def _metadata(run: Run) -> dict[str, dict[str, str]]:
    """Metadata records (string to string): the run's columns, and its provenance's sections
    as JSON text."""
    columns = {
        column: getattr(run, column)
        for column in (
            "id",
            "rig",
            "kind",
            "status",
            "schedule",
            "alpha",
            "revolutions_done",
            "reason",
            "started_at",
            "ended_at",
        )
    }
    columns["reason"] = None if run.reason is None else redact(run.reason)
    run_record = {key: "" if value is None else str(value) for key, value in columns.items()}
    run_record["exported_by"] = json.dumps(code_version())
    provenance = redact_json(run.provenance or {})
    return {
        "run": run_record,
        "provenance": {key: json.dumps(value) for key, value in provenance.items()},
    }
