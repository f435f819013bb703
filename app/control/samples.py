"""The loop's recent timings in a fixed NumPy ring, so that a status reads percentiles of them
without converting thousands of Python floats each time (it did, once per tick, on the event
loop)."""

from __future__ import annotations

import numpy as np


class RecentSamples:
    """The last `capacity` values appended; one thread appends, any thread reads."""

    def __init__(self, capacity: int = 2000) -> None:
        self._values = np.zeros(capacity)
        self._count = 0

    def append(self, value: float) -> None:
        self._values[self._count % len(self._values)] = value
        self._count += 1

    def percentiles(self, *q: float) -> list[float]:
        """The q-th percentiles of the recent values (0 while there are none)."""
        if self._count == 0:
            return [0.0] * len(q)
        recent = self._values[: min(self._count, len(self._values))]
        return [float(v) for v in np.percentile(recent, q)]
