"""Actions: one revolution's schedule of joint targets plus its control cost (paper, section 3)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from hardware.interfaces import NEUTRAL_NOTCH, Targets

FRAMES_PER_REVOLUTION = 8
A1_AMPLITUDES_NOTCHES = (20, 30)
A1_COST = 5.0


@dataclass(frozen=True)
class Hold:
    """a0: the joints stay at their previous targets for one revolution; costs nothing."""

    name: str = "a0"
    frames: int = FRAMES_PER_REVOLUTION
    cost: float = 0.0

    def schedule(self, previous: Targets) -> list[Targets]:
        return [previous] * self.frames


@dataclass(frozen=True)
class Ellipse:
    """An ellipse in joint space about `center`, one revolution of `frames` target points.

    a1 is the paper's 20 × 30-notch ellipse with 8 points per 720 ms revolution. The revolution
    ends back at its start phase so that consecutive revolutions join without a jump.
    """

    name: str = "a1"
    amplitudes_notches: tuple[float, float] = A1_AMPLITUDES_NOTCHES
    frames: int = FRAMES_PER_REVOLUTION
    cost: float = A1_COST
    center: Targets = (NEUTRAL_NOTCH, NEUTRAL_NOTCH)

    def __post_init__(self) -> None:
        if self.frames < 3:
            raise ValueError(
                f"an ellipse needs at least 3 points per revolution, got {self.frames}"
            )
        if min(self.amplitudes_notches) < 0:
            raise ValueError(f"amplitudes must be >= 0 notches, got {self.amplitudes_notches}")

    def schedule(self, previous: Targets) -> list[Targets]:
        a1, a2 = self.amplitudes_notches
        points = []
        for k in range(1, self.frames + 1):
            phase = 2.0 * math.pi * k / self.frames
            points.append(
                (
                    round(self.center[0] + a1 * math.cos(phase)),
                    round(self.center[1] + a2 * math.sin(phase)),
                )
            )
        return points


Action = Hold | Ellipse
