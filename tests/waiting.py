"""Waiting in the tests: the one loop that polls for a server, a thread or a process.

A wait ends as soon as what it awaits holds; its timeout only turns a hang into a failure, so it
is generous (`PATIENCE_S`): a loaded machine makes a test slower, never failing.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")
PATIENCE_S = 120.0


def wait_until(
    get: Callable[[], T],
    done: Callable[[T], bool] = bool,
    what: str = "the condition",
    timeout_s: float = PATIENCE_S,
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
