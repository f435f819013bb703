"""Runs programs on a fresh simulated rig through the real control loop, collecting what it saw."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from app.control.actions import A1_AMPLITUDES_NOTCHES, paper_actions
from app.control.clock import SimulatedClock
from app.control.events import FrameEvent, LoopEvent, ProgramEnded, RevolutionEvent
from app.control.loop import ControlLoop
from app.control.programs import Program
from app.vision.thresholds import VisionThresholds
from hardware.sim.params import SimParams
from hardware.sim.rig import SimCameraSettings, SimRig, build_sim_rig

LOOP_PERIOD_S = 0.090
SETTLE_REVOLUTIONS = 1


@dataclass
class Recording:
    """Everything the loop reported while running programs (idle ticks left out)."""

    frames: list[FrameEvent] = field(default_factory=list)
    revolutions: list[RevolutionEvent] = field(default_factory=list)
    endings: list[ProgramEnded] = field(default_factory=list)

    def __call__(self, event: LoopEvent) -> None:
        if isinstance(event, FrameEvent | RevolutionEvent) and event.program is None:
            return  # idle ticks between programs are not part of any run
        if isinstance(event, FrameEvent):
            self.frames.append(event)
        elif isinstance(event, RevolutionEvent):
            self.revolutions.append(event)
        else:
            self.endings.append(event)

    def of(self, program: Program) -> list[RevolutionEvent]:
        """The revolutions one program ran."""
        return [r for r in self.revolutions if r.program is program]


@dataclass
class SimSession:
    """A simulated rig at rest, its control loop, and a recording of everything it reports."""

    rig: SimRig
    loop: ControlLoop
    recording: Recording

    def run(self, program: Program) -> list[RevolutionEvent]:
        """Run one program to its end and return its revolutions."""
        self.loop.start_program(program)
        self.loop.run_until_idle()
        return self.recording.of(program)


def sim_session(
    seed: int = 0,
    amplitudes_notches: tuple[float, float] = A1_AMPLITUDES_NOTCHES,
    params: SimParams | None = None,
    camera: SimCameraSettings | None = None,
    thresholds: VisionThresholds | None = None,
) -> SimSession:
    """A fresh rig from rest, settled for one revolution of hold so H̄ at rest is measured."""
    rig = build_sim_rig(seed=seed, params=params, camera=camera)
    clock = SimulatedClock(LOOP_PERIOD_S, rig.advance, speed=math.inf)
    loop = ControlLoop(rig.servo, rig.camera, clock, paper_actions(amplitudes_notches), thresholds)
    recording = Recording()
    loop.run_revolutions(SETTLE_REVOLUTIONS)
    loop.subscribe(recording)
    return SimSession(rig, loop, recording)


def run_programs(programs: Sequence[Program], seed: int = 0, **kwargs) -> Recording:
    """Run programs one after another on one fresh rig (the ball is not reset between them)."""
    session = sim_session(seed=seed, **kwargs)
    for program in programs:
        session.run(program)
    return session.recording
