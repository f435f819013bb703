"""The interpreter's switch interval, shortened while any control loop runs and restored after.

It is one setting of the whole process, so it has one owner: each running loop holds it, and the
interval the process had before the first holder comes back when the last one lets go. Two loops
that saved and restored it each on their own (overlapping tests, a server and a Gymnasium
environment) left it short for good, or restored it under a loop still running.
"""

from __future__ import annotations

import sys
import threading

# A loop thread woken at its deadline waits at most about this long for the GIL behind the
# server's threads (the default 5 ms was the loop's p99 tick error under 65 viewers).
LOOP_SWITCH_INTERVAL_S = 0.00025

_lock = threading.Lock()
_holders = 0
_saved_s = 0.0


def hold() -> None:
    """Shorten the switch interval to LOOP_SWITCH_INTERVAL_S (never lengthen it) until `release`."""
    global _holders, _saved_s
    with _lock:
        if _holders == 0:
            _saved_s = sys.getswitchinterval()
            sys.setswitchinterval(min(LOOP_SWITCH_INTERVAL_S, _saved_s))
        _holders += 1


def release() -> None:
    """Let go of one `hold`; the last one restores the interval the process had before."""
    global _holders
    with _lock:
        if _holders == 0:
            raise RuntimeError("the switch interval is not held")
        _holders -= 1
        if _holders == 0:
            sys.setswitchinterval(_saved_s)
