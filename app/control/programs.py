"""Programs: what chooses each revolution's action — a fixed schedule or a policy on features."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Protocol

import numpy as np

from app.learning.policies import Policy
from app.vision.features import RevolutionFeatures

ACTION_NAMES = ("a0", "a1")
SAFE_ACTION = "a0"


class Mode(StrEnum):
    IDLE = "idle"
    EXPLORATION = "exploration"
    CONTROL = "control"
    EVALUATION = "evaluation"
    ESTOP = "estop"


class Program(Protocol):
    """Chooses the action of each revolution until it returns None (finished)."""

    mode: Mode
    label: str
    planned_revolutions: int | None

    def next_action(self, last: RevolutionFeatures) -> str | None: ...


@dataclass
class ScheduleProgram:
    """Plays a fixed list of actions, one per revolution (exploration)."""

    actions: Sequence[str]
    label: str = "schedule"
    mode: Mode = Mode.EXPLORATION
    _position: int = field(default=0, init=False)

    @property
    def planned_revolutions(self) -> int:
        return len(self.actions)

    def next_action(self, last: RevolutionFeatures) -> str | None:
        if self._position >= len(self.actions):
            return None
        self._position += 1
        return self.actions[self._position - 1]


@dataclass
class PolicyProgram:
    """Asks a policy once per revolution with the features it reads; a revolution without valid
    features gets the safe hold."""

    policy: Policy
    revolutions: int | None = None
    label: str = "policy"
    mode: Mode = Mode.CONTROL
    lost_ball_revolutions: int = field(default=0, init=False)
    _decided: int = field(default=0, init=False)

    @property
    def planned_revolutions(self) -> int | None:
        return self.revolutions

    def next_action(self, last: RevolutionFeatures) -> str | None:
        if self.revolutions is not None and self._decided >= self.revolutions:
            return None
        self._decided += 1
        if not last.valid:
            self.lost_ball_revolutions += 1
            return SAFE_ACTION
        index = int(self.policy.decide(np.asarray(last.vector(self.policy.features))))
        return ACTION_NAMES[index]


@dataclass
class SettleFirst:
    """Holds (a0) until the ball is at rest, then plays `program`.

    Exploration and evaluation assume they start at rest (the fit takes each run's first start
    state as the rest state). While `settling`, the action just chosen is such a hold, which the
    control loop reports as a settle revolution, not a transition. At rest: H̄ within
    `rest_h_bar_px` for `revolutions` revolutions in a row, or `max_revolutions` of hold,
    whichever comes first. `settle_h_bars` keeps the
    H̄ (None where invalid) of each revolution held.
    """

    program: Program
    rest_h_bar_px: float
    revolutions: int = 2
    max_revolutions: int = 30
    settling: bool = field(default=True, init=False)
    settle_h_bars: list[float | None] = field(default_factory=list, init=False)
    _held: int = field(default=0, init=False)

    @property
    def mode(self) -> Mode:
        return self.program.mode

    @property
    def label(self) -> str:
        return self.program.label

    @property
    def planned_revolutions(self) -> int | None:
        return self.program.planned_revolutions

    def next_action(self, last: RevolutionFeatures) -> str | None:
        if self.settling:
            if self._held:  # `last` is the revolution just held
                self.settle_h_bars.append(last.h_bar if last.valid else None)
            if not self._at_rest() and self._held < self.max_revolutions:
                self._held += 1
                return SAFE_ACTION
            self.settling = False
        return self.program.next_action(last)

    def _at_rest(self) -> bool:
        recent = self.settle_h_bars[-self.revolutions :]
        return len(recent) == self.revolutions and all(
            h is not None and h <= self.rest_h_bar_px for h in recent
        )
