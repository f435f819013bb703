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

    def admit(self, client: str) -> int | None:
        """Count a sign-in as a wrong token before its token is checked (`succeeded` takes it
        back), so that sign-ins at once cannot all pass before the first is counted; None if it
        may go on, else the seconds until this client may try again."""
        now = self._clock()
        with self._lock:
            failures = self._failures.pop(client, deque())
            while failures and failures[0] <= now - self.window_s:
                failures.popleft()
            if len(failures) >= self.max_failures:
                self._failures[client] = failures
                return max(1, math.ceil(failures[0] + self.window_s - now))
            failures.append(now)
            self._failures[client] = failures
            while len(self._failures) > MAX_CLIENTS:
                self._failures.popitem(last=False)
            return None

    def succeeded(self, client: str) -> None:
        """The admitted sign-in's token was right: it was no wrong token."""
        with self._lock:
            failures = self._failures.get(client)
            if failures:
                failures.pop()
