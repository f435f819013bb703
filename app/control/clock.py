"""Loop clocks: wall-clock deadlines for a real rig, a physics-advancing clock for the simulator."""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable


class Clock(ABC):
    """Paces the control loop; `wait_next` returns when the next tick is due."""

    def __init__(self, period_s: float) -> None:
        if period_s <= 0:
            raise ValueError(f"period must be positive, got {period_s}")
        self.period_s = period_s
        self.ticks = 0
        self.overruns = 0
        self.last_lateness_s = 0.0

    @abstractmethod
    def now_s(self) -> float:
        """Time on this clock's time line (rig time)."""

    @abstractmethod
    def wait_next(self) -> None:
        """Block until the next tick is due."""

    def reset(self) -> None:
        """Start counting deadlines afresh from now (after a pause such as an e-stop)."""

    @property
    def wall_period_s(self) -> float:
        """Wall-clock seconds between ticks when on time (0: as fast as the CPU allows)."""
        return self.period_s


class _Deadlines:
    """Deadlines `t0 + k·period` on a wall clock: lateness never accumulates into drift."""

    def __init__(self, period_s: float) -> None:
        self.period_wall_s = period_s
        self.t0 = time.perf_counter()
        self.k = 0

    def wait(self) -> tuple[float, bool]:
        """Sleep to the next deadline; return (lateness_s, overran)."""
        self.k += 1
        deadline = self.t0 + self.k * self.period_wall_s
        now = time.perf_counter()
        if now > deadline + self.period_wall_s:
            missed = math.floor((now - deadline) / self.period_wall_s)
            self.k += missed
            return now - deadline, True
        if now < deadline:
            time.sleep(deadline - now)
        return time.perf_counter() - deadline, now > deadline


class WallClock(Clock):
    """Real time: the rig's world moves on its own; ticks are wall-clock deadlines."""

    def __init__(self, period_s: float) -> None:
        super().__init__(period_s)
        self._deadlines = _Deadlines(period_s)

    def now_s(self) -> float:
        return time.perf_counter() - self._deadlines.t0

    def wait_next(self) -> None:
        lateness, overran = self._deadlines.wait()
        self.ticks += 1
        self.overruns += overran
        self.last_lateness_s = lateness

    def reset(self) -> None:
        self._deadlines = _Deadlines(self.period_s)


class SimulatedClock(Clock):
    """Simulated time: each tick advances the physics by one period.

    `speed` is how many times faster than real time to run (1 = real time);
    `math.inf` runs as fast as the CPU allows, through exactly the same loop code.
    """

    def __init__(
        self, period_s: float, advance: Callable[[float], None], speed: float = math.inf
    ) -> None:
        super().__init__(period_s)
        if not speed > 0:
            raise ValueError(f"sim speed must be positive, got {speed}")
        self._advance = advance
        self.speed = speed
        self._sim_time_s = 0.0
        self._deadlines = None if math.isinf(speed) else _Deadlines(period_s / speed)

    def now_s(self) -> float:
        return self._sim_time_s

    def wait_next(self) -> None:
        self._advance(self.period_s)
        self._sim_time_s += self.period_s
        self.ticks += 1
        if self._deadlines is not None:
            lateness, overran = self._deadlines.wait()
            self.overruns += overran
            self.last_lateness_s = lateness

    def reset(self) -> None:
        if self._deadlines is not None:
            self._deadlines = _Deadlines(self.period_s / self.speed)

    @property
    def wall_period_s(self) -> float:
        return self.period_s / self.speed
