"""A cap on wrong tokens at sign-in: after `max_failures` from one client within a minute, its
sign-ins get 429 until the oldest of them is a minute old, so a token cannot be guessed through
the sign-in box at speed (a right token is refused too meanwhile: else a guess that hits would
still get through)."""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict, deque
from collections.abc import Callable

WINDOW_S = 60.0
MAX_CLIENTS = 10_000  # clients remembered; the least recently failing are forgotten first


class SignInLimit:
    def __init__(
        self,
        max_failures: int,
        window_s: float = WINDOW_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.max_failures = max_failures
        self.window_s = window_s
        self._clock = clock
        self._failures: OrderedDict[str, deque[float]] = OrderedDict()
        self._lock = threading.Lock()

    def retry_after_s(self, client: str) -> int | None:
        """Seconds until this client may try again, or None when it may now."""
        now = self._clock()
        with self._lock:
            failures = self._failures.get(client)
            if failures is None:
                return None
            while failures and failures[0] <= now - self.window_s:
                failures.popleft()
            if not failures:
                del self._failures[client]
                return None
            if len(failures) < self.max_failures:
                return None
            return max(1, math.ceil(failures[0] + self.window_s - now))

    def failed(self, client: str) -> None:
        with self._lock:
            failures = self._failures.pop(client, deque())
            failures.append(self._clock())
            self._failures[client] = failures
            while len(self._failures) > MAX_CLIENTS:
                self._failures.popitem(last=False)
