"""The run on the rig now, kept in memory so that status and stream never wait on the database:
its revolutions counted, an evaluation scored as it goes, its holds before the first transition."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from app.control.events import RevolutionEvent
from app.control.programs import Program
from app.service.run_state import RunState
from app.storage.recorder import Recorder, SettleRecord
from app.vision.features import RevolutionFeatures

# A model's grounding: the state of a revolution, labelling it on the live trace.
StateOf = Callable[[RevolutionFeatures], int]


@dataclass
class LiveRun:
    """The run on the rig now: its program, its run as last published, and the sums behind an
    evaluation's H̄ and C̄ over its valid revolutions."""

    program: Program
    run: RunState
    state_of: StateOf | None = None
    valid_revolutions: int = 0
    sum_h_bar: float = 0.0
    sum_cost: float = 0.0
    video_lead_in: int = 0  # frames of its video before its first row (app.storage.models)

    @property
    def id(self) -> int:
        return self.run.id

    def record(self, event: RevolutionEvent) -> None:
        update: dict[str, Any] = {"revolutions_done": event.index + 1}
        if event.valid:
            self.valid_revolutions += 1
            self.sum_h_bar += event.features.h_bar
            self.sum_cost += event.cost
        self.run = replace(self.run, **update)
        if self.valid_revolutions:
            n = self.valid_revolutions
            self.run = self.run.scored(self.sum_h_bar / n, self.sum_cost / n)

    def settle(self, event: RevolutionEvent, recorder: Recorder) -> None:
        """A hold before the first transition: recorded on the run, never as a transition."""
        h_bar = event.features.h_bar if event.features.valid else None
        h_bars = [*self.run.settle_h_bars, h_bar]
        recorder.put(SettleRecord(self.id, tuple(h_bars)))
        self.run = replace(self.run, settle_h_bars=h_bars)

    def state(self, features: RevolutionFeatures) -> int | None:
        return self.state_of(features) if self.state_of and features.valid else None
