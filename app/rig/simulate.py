"""Runs programs on a fresh simulated rig through the real control loop, collecting what it saw.

Every experiment (`gyre sim`, `explore`, `evaluate`, `reproduce`, the benchmarks) builds its rig
here from a `RigConfig`, by default `RigConfig()`, the same rig `gyre serve` drives.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from app.control.events import FrameEvent, LoopEvent, ProgramEnded, RevolutionEvent
from app.control.loop import ControlLoop
from app.control.programs import Program
from app.rig.config import Rig, RigConfig, open_rig
from hardware.sim.camera import SceneStyle
from hardware.sim.params import SimParams

SETTLE_REVOLUTIONS = 1


@dataclass
class Recording:
    """Everything the loop reported while running programs (idle ticks left out)."""

    frames: list[FrameEvent] = field(default_factory=list)
    revolutions: list[RevolutionEvent] = field(default_factory=list)
    endings: list[ProgramEnded] = field(default_factory=list)

    def __call__(self, event: LoopEvent) -> None:
        # A tuple, not FrameEvent | RevolutionEvent: that union would be built at every event.
        if isinstance(event, (FrameEvent, RevolutionEvent)) and event.program is None:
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

    rig: Rig
    loop: ControlLoop
    recording: Recording

    def run(self, program: Program) -> list[RevolutionEvent]:
        """Run one program to its end and return its revolutions."""
        self.loop.start_program(program)
        self.loop.run_until_idle()
        return self.recording.of(program)


def rig_loop(rig: Rig) -> ControlLoop:
    """The control loop of an opened rig, as the server runs it."""
    return ControlLoop(
        rig.servo,
        rig.camera,
        rig.clock,
        rig.actions,
        rig.thresholds,
        home_targets=rig.home_targets,
        release_on_estop=rig.release_on_estop,
    )


def sim_session(
    seed: int | None = None,
    config: RigConfig | None = None,
    params: SimParams | None = None,
    style: SceneStyle | None = None,
) -> SimSession:
    """A fresh simulated rig from rest, as fast as the CPU allows, settled for one revolution of
    hold so H̄ at rest is measured. `seed` overrides the config's [sim] seed."""
    config = config or RigConfig()
    if config.kind != "sim":
        raise ValueError('a simulated session needs a simulated rig (kind = "sim")')
    if seed is not None:
        config = config.replace("sim", seed=seed)
    rig = open_rig(config, sim_speed=math.inf, params=params, style=style)
    loop = rig_loop(rig)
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
