"""What runs inside the fit worker process. Kept small: the worker imports this module and the
fit's own code, never the server or the `gyre` command line that started it."""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from typing import Any, TypeVar

from app.control.schedules import probing_run
from app.learning.fit import fit_model
from app.learning.synthetic import paper_like_transitions
from app.storage.provenance import code_version

T = TypeVar("T")

# Progress goes back to the server through one queue, given to the worker when it starts.
_reports: Any = None
# How often the worker checks that the server that started it still runs.
PARENT_POLL_S = 1.0
# The worker's niceness: a fit is background work, and on two cores a fit at the server's own
# priority takes the CPU from the server's threads while one of them holds the GIL the control
# loop waits for (benchmarks/fit_load.py).
WORKER_NICENESS = 10


def start_worker(queue: Any) -> None:
    """The worker's initializer: keep the server's report queue, yield the CPU to the server,
    and end with the server."""
    global _reports
    _reports = queue
    os.nice(WORKER_NICENESS)
    watch = threading.Thread(target=_exit_with_parent, args=(os.getppid(),), daemon=True)
    watch.start()


def _exit_with_parent(parent: int) -> None:
    """Exit once the server is gone (killed, say: nothing told the worker), rather than live on
    as an orphan holding its memory. The orphan is re-parented, so its parent's pid changes."""
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_S)
    os._exit(1)


def warm_up_fit() -> None:
    """A small fit: the worker imports and first runs the grounding and the solver here, not in
    the first request (that cost 3.6 s of a 0.2 s fit), and finds the code's version that each
    model's provenance records (git, in a checkout)."""
    fit_model(paper_like_transitions([probing_run(range(1, 11))]), 1.0, seeds=(0,))
    code_version()


class QueuedProgress:
    """A job's Progress in the worker: each call becomes a message (job key, method, args)."""

    def __init__(self, key: int) -> None:
        self._key = key

    def start(self, phase: str, total: int) -> None:
        _reports.put((self._key, "start", (phase, total)))

    def advance(self, steps: int = 1, stage: str | None = None) -> None:
        _reports.put((self._key, "advance", (steps, stage)))


def reporting(key: int, job: Callable[..., T]) -> T:
    """Run the job with a QueuedProgress; its last message says the job's reports are all sent."""
    try:
        return job(progress=QueuedProgress(key))
    finally:
        _reports.put((key, "end", ()))  # after every report of the job, on the same queue
