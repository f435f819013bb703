"""The rig's status as the service reports it: a plain object read without any lock."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from app.control.loop import LoopStats
from app.control.programs import Mode
from app.service.run_state import RunState
from app.vision.detect import Detection


@dataclass(frozen=True)
class RigStatus:
    """The rig now: its mode and run, the loop's and the recorder's health, the last detection
    and the camera's health (how old its newest frame is, how many frames went unread)."""

    mode: Mode
    run: RunState | None
    active_policy_id: int | None
    estop_reason: str | None
    faults: tuple[str, ...]
    stats: LoopStats
    recorder_backlog: int
    recorder_failures: int
    recorder_spill: Path | None
    video_dropped_frames: int | None  # None: no video (GYRE_VIDEO=off)
    video_backlog_frames: int | None
    last_detection: Detection | None
    frame_age_s: float | None
    dropped_frames: int | None
    rig: str
    rig_name: str
    sim_speed: float
