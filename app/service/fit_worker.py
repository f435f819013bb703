"""The process that runs model fits, away from the event loop and the control-loop thread."""

from __future__ import annotations

import asyncio
import logging
import multiprocessing
import threading
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import TypeVar

from app.control.schedules import probing_run
from app.learning.fit import fit_model
from app.learning.synthetic import paper_like_transitions

T = TypeVar("T")
log = logging.getLogger(__name__)


def warm_up_fit() -> None:
    """A small fit: the worker imports and first runs scikit-learn and the solver here, not in the
    first request (that cost 3.6 s of a 0.2 s fit)."""
    fit_model(paper_like_transitions([probing_run(range(1, 11))]), 1.0, seeds=(0,))


class FitWorkerCrashed(RuntimeError):
    """The worker process died during a job (killed, out of memory); a new one is ready."""


class FitWorker:
    """One spawned worker process (never forked from the server's threads), started again if it
    dies, so that one crashed fit does not break every fit after it."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._pool = self._new_pool()

    @staticmethod
    def _new_pool() -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))

    def warm_up(self) -> None:
        """Start the worker process and run `warm_up_fit` in it, without waiting for either."""
        self._pool.submit(warm_up_fit).add_done_callback(_log_warm_up_failure)

    async def run(self, job: Callable[[], T]) -> T:
        """The job's result; its own exceptions propagate, a dead worker is FitWorkerCrashed."""
        pool = self._pool
        try:
            return await asyncio.get_running_loop().run_in_executor(pool, job)
        except BrokenProcessPool as error:
            self._replace(pool)
            raise FitWorkerCrashed(
                "the fit worker process died during the fit; it was restarted, try again"
            ) from error

    def _replace(self, broken: ProcessPoolExecutor) -> None:
        with self._lock:
            if self._pool is broken:  # concurrent failures restart it once
                broken.shutdown(wait=False, cancel_futures=True)
                self._pool = self._new_pool()

    def shutdown(self) -> None:
        self._pool.shutdown(cancel_futures=True)


def _log_warm_up_failure(future: Future) -> None:
    if not future.cancelled() and future.exception() is not None:
        log.warning("the fit worker's warm-up failed: %s", future.exception())
