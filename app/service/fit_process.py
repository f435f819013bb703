"""What runs inside the fit worker process. Kept small: the worker imports this module and the
fit's own code, never the server or the `gyre` command line that started it."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from app.control.schedules import probing_run
from app.learning.fit import fit_model
from app.learning.synthetic import paper_like_transitions

T = TypeVar("T")

# Progress goes back to the server through one queue, given to the worker when it starts.
_reports: Any = None


def install_reports(queue: Any) -> None:
    """The worker's initializer: keep the server's report queue."""
    global _reports
    _reports = queue


def warm_up_fit() -> None:
    """A small fit: the worker imports and first runs scikit-learn and the solver here, not in the
    first request (that cost 3.6 s of a 0.2 s fit)."""
    fit_model(paper_like_transitions([probing_run(range(1, 11))]), 1.0, seeds=(0,))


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
