"""Real-time scheduling of the control-loop thread (Linux SCHED_FIFO), as robot controllers run.

Under the normal scheduler a thread woken at its deadline waits for a core whenever other
processes keep both busy, up to a scheduler tick (4 ms here): the loop's tick error under 65
viewers on two cores. At a FIFO priority it takes a core at once. It needs CAP_SYS_NICE (root, or
`docker run --cap-add SYS_NICE`) or an rtprio limit (`ulimit -r`, systemd `LimitRTPRIO=`).
"""

from __future__ import annotations

import logging
import os

log = logging.getLogger(__name__)


def request_fifo(priority: int) -> str:
    """Put the calling thread on SCHED_FIFO at `priority`; how it is scheduled now, in words.

    Refused (no privilege, not Linux) it stays where it was, with a warning and words that say
    why: the loop runs either way, only its timing is at stake.
    """
    if not hasattr(os, "sched_setscheduler"):
        return _refused("real-time scheduling needs Linux")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))  # 0: this thread
    except OSError as refusal:
        return _refused(f"SCHED_FIFO {priority} refused: {refusal.strerror}; needs CAP_SYS_NICE")
    return f"SCHED_FIFO {priority}"


def _refused(reason: str) -> str:
    log.warning("the control loop runs at normal priority: %s", reason)
    return f"normal ({reason})"
