"""Polling for the tests: the one loop that waits for a server, a thread or a process."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")


def wait_until(
    get: Callable[[], T],
    done: Callable[[T], bool] = bool,
    what: str = "the condition",
    timeout_s: float = 10.0,
    interval_s: float = 0.02,
) -> T:
    """Call `get` until `done` holds for what it returns, and return that; TimeoutError naming
    `what` (what was awaited) once `timeout_s` has passed."""
    deadline = time.monotonic() + timeout_s
    while not done(value := get()):
        if time.monotonic() > deadline:
            raise TimeoutError(f"{what}: not within {timeout_s} s")
        time.sleep(interval_s)
    return value
