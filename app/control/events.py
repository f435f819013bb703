"""What the control loop reports to its listeners: frames, revolutions, and program endings."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from app.control.programs import Mode, Program
from app.vision.detect import Detection
from app.vision.features import RevolutionFeatures
from hardware.interfaces import Targets


class ProgramStatus(StrEnum):
    COMPLETED = "completed"
    ABORTED = "aborted"
    FAILED = "failed"


@dataclass(frozen=True)
class FrameEvent:
    """One tick: the frame's detection and the targets commanded right after it."""

    tick: int
    t_s: float
    detection: Detection
    targets: Targets
    action: str
    mode: Mode
    program: Program | None
    revolution: int
    frame_in_revolution: int


@dataclass(frozen=True)
class RevolutionEvent:
    """One finished revolution: a transition from `start` under `action` to `features`."""

    program: Program | None
    index: int
    action: str
    cost: float
    start: RevolutionFeatures
    features: RevolutionFeatures
    frames: tuple[FrameEvent, ...]
    settling: bool = False  # a hold before the program's first transition (SettleFirst)
    # The camera images of `frames`, one each, when the loop keeps them (`keep_images`: the
    # service's video); empty otherwise, so that a recording of many revolutions stays small.
    images: tuple[np.ndarray, ...] = field(default=(), repr=False, compare=False)

    @property
    def valid(self) -> bool:
        return self.start.valid and self.features.valid


@dataclass(frozen=True)
class ProgramEnded:
    """A program left the loop: finished, stopped by a user, or ended by a fault."""

    program: Program
    status: ProgramStatus
    revolutions: int
    reason: str | None = None


LoopEvent = FrameEvent | RevolutionEvent | ProgramEnded
