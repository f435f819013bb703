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
