"""The two driver interfaces every rig provides: a servo bus taking notch targets, and a camera."""

from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

NEUTRAL_NOTCH = 127
DEGREES_PER_NOTCH = 180.0 / 254.0

Targets = tuple[int, int]


class DriverFault(RuntimeError):
    """A device stopped answering or misbehaved; the rig must go to a safe hold."""


@dataclass(frozen=True)
class JointLimits:
    """Inclusive per-joint limits in notches (0–254 on a Mini SSC, 127 = neutral)."""

    lower_notches: Targets = (67, 67)
    upper_notches: Targets = (187, 187)

    def __post_init__(self) -> None:
        for lo, hi in zip(self.lower_notches, self.upper_notches, strict=True):
            if not 0 <= lo <= hi <= 254:
                raise ValueError(
                    f"joint limits must satisfy 0 <= lower <= upper <= 254, got {lo}..{hi}"
                )

    def clamp(self, targets: Targets) -> tuple[Targets, bool]:
        """Return the targets clamped into the limits and whether any was changed."""
        clamped = tuple(
            min(max(int(t), lo), hi)
            for t, lo, hi in zip(targets, self.lower_notches, self.upper_notches, strict=True)
        )
        return (clamped[0], clamped[1]), clamped != tuple(int(t) for t in targets)


class ServoBus(ABC):
    """Sends joint targets in notches. Every command passes through `write`, which clamps.

    `verified`: the device confirms that it is there (it answers at open, or cannot be lost);
    False for a controller that never answers, whose commands may go nowhere unnoticed.
    """

    verified = True

    def __init__(self, limits: JointLimits) -> None:
        self.limits = limits
        self.clamped_count = 0
        self.last_targets: Targets | None = None
        self._lock = threading.Lock()

    def write(self, targets: Targets) -> Targets:
        """Clamp the targets into the joint limits, send them, and return what was sent."""
        safe, changed = self.limits.clamp(targets)
        with self._lock:
            if changed:
                self.clamped_count += 1
            self._send(safe)
            self.last_targets = safe
        return safe

    @abstractmethod
    def _send(self, targets: Targets) -> None:
        """Deliver already-clamped targets to the device; raise DriverFault on failure."""

    def release(self) -> None:
        """Stop the servo pulses so the servos go limp (e-stop with `estop = "release"`).

        The one command that bypasses `write` and its clamp: it sends no position at all.
        Raises NotImplementedError where the controller has no such command (the Mini SSC),
        DriverFault if the device does not take it.
        """
        raise NotImplementedError(f"{type(self).__name__} cannot release its servos")

    def reconnect(self) -> None:
        """Re-open the device after a fault (no-op for drivers that cannot lose it)."""

    def controller_errors(self) -> list[str]:
        """Errors the controller had latched when it was last opened, once (none for controllers
        without a register for them); the loop shows them on the rig's status."""
        return []

    def close(self) -> None:
        """Release the device."""


@dataclass(frozen=True)
class Frame:
    """One camera image (BGR uint8, rows × columns × 3) and when it was taken."""

    image: np.ndarray
    t_s: float
    index: int


class Camera(ABC):
    """Delivers the newest frame; never a stale one from a driver's buffer."""

    # Frames the driver received but nobody read (a newer one replaced them); None: not counted.
    dropped_frames: int | None = None
    # How long `read_latest` may wait for a frame before it faults (0: it never waits).
    read_timeout_s: float = 0.0

    @property
    def frame_age_s(self) -> float | None:
        """Seconds since the newest frame was captured; None where the driver cannot tell."""
        return None

    @abstractmethod
    def read_latest(self) -> Frame:
        """Return the newest frame; raise DriverFault if none arrives in time."""

    def reconnect(self) -> None:
        """Re-open the device after a fault (no-op for drivers that cannot lose it)."""

    def close(self) -> None:
        """Release the device."""
