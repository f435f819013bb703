"""The process that runs model fits, away from the event loop and the control-loop thread."""

from __future__ import annotations

import asyncio
import itertools
import logging
import multiprocessing
import threading
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from functools import partial
from typing import Any, TypeVar

from app.control.schedules import probing_run
from app.learning.fit import fit_model
from app.learning.synthetic import paper_like_transitions
from app.progress import Progress

T = TypeVar("T")
log = logging.getLogger(__name__)
SPAWN = multiprocessing.get_context("spawn")


def warm_up_fit() -> None:
    """A small fit: the worker imports and first runs scikit-learn and the solver here, not in the
    first request (that cost 3.6 s of a 0.2 s fit)."""
    fit_model(paper_like_transitions([probing_run(range(1, 11))]), 1.0, seeds=(0,))


class FitWorkerCrashed(RuntimeError):
    """The worker process died during a job (killed, out of memory); a new one is ready."""


# ----- in the worker process: progress goes back to the server through one queue -----
_reports: Any = None


def _install_reports(queue: Any) -> None:
    global _reports
    _reports = queue


class _QueuedProgress:
    """A job's Progress in the worker: each call becomes a message (job key, method, args)."""

    def __init__(self, key: int) -> None:
        self._key = key

    def start(self, phase: str, total: int) -> None:
        _reports.put((self._key, "start", (phase, total)))

    def advance(self, steps: int = 1, stage: str | None = None) -> None:
        _reports.put((self._key, "advance", (steps, stage)))


def _reporting(key: int, job: Callable[..., T]) -> T:
    try:
        return job(progress=_QueuedProgress(key))
    finally:
        _reports.put((key, "end", ()))  # after every report of the job, on the same queue


# ----- in the server -----
# How long a finished job's last progress reports may take to arrive.
REPORTS_TIMEOUT_S = 5.0


class _Listener:
    """A running job's Progress, and a future resolved once its last report has been handled."""

    def __init__(self, progress: Progress, loop: asyncio.AbstractEventLoop) -> None:
        self.progress = progress
        self.loop = loop
        self.ended: asyncio.Future[None] = loop.create_future()


def _resolve(future: asyncio.Future[None]) -> None:
    if not future.done():
        future.set_result(None)


class FitWorker:
    """One spawned worker process (never forked from the server's threads), started again if it
    dies, so that one crashed fit does not break every fit after it.

    A job may report progress: its calls reach the caller's Progress on a reader thread.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._reports = SPAWN.Queue()
        self._listeners: dict[int, _Listener] = {}
        self._keys = itertools.count()
        self._reader = threading.Thread(target=self._read_reports, name="fit-progress", daemon=True)
        self._reader.start()
        self._pool = self._new_pool()

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=1,
            mp_context=SPAWN,
            initializer=_install_reports,
            initargs=(self._reports,),
        )

    def warm_up(self) -> None:
        """Start the worker process and run `warm_up_fit` in it, without waiting for either."""
        self._pool.submit(warm_up_fit).add_done_callback(_log_warm_up_failure)

    async def run(self, job: Callable[..., T], progress: Progress | None = None) -> T:
        """The job's result; its own exceptions propagate, a dead worker is FitWorkerCrashed.

        With `progress`, the job is called with a `progress=` argument whose reports reach it.
        """
        pool = self._pool
        key = next(self._keys)
        loop = asyncio.get_running_loop()
        if progress is not None:
            listener = self._listeners[key] = _Listener(progress, loop)
            job = partial(_reporting, key, job)
        try:
            result = await loop.run_in_executor(pool, job)
            if progress is not None:  # the result overtakes the reports: let them arrive first
                await asyncio.wait({listener.ended}, timeout=REPORTS_TIMEOUT_S)
            return result
        except BrokenProcessPool as error:
            self._replace(pool)
            raise FitWorkerCrashed(
                "the fit worker process died during the fit; it was restarted, try again"
            ) from error
        finally:
            self._listeners.pop(key, None)

    def _read_reports(self) -> None:
        while (report := self._reports.get()) is not None:
            key, method, args = report
            listener = self._listeners.get(key)
            if listener is None:  # the job failed or was cancelled: nobody listens any more
                continue
            if method == "end":
                listener.loop.call_soon_threadsafe(_resolve, listener.ended)
                continue
            try:
                getattr(listener.progress, method)(*args)
            except Exception:  # a listener's bug must not stop the reports of later fits
                log.exception("a fit progress listener failed")

    def _replace(self, broken: ProcessPoolExecutor) -> None:
        with self._lock:
            if self._pool is broken:  # concurrent failures restart it once
                broken.shutdown(wait=False, cancel_futures=True)
                self._pool = self._new_pool()

    def shutdown(self) -> None:
        self._pool.shutdown(cancel_futures=True)
        self._reports.put(None)
        self._reader.join(timeout=5.0)


def _log_warm_up_failure(future: Future) -> None:
    if not future.cancelled() and future.exception() is not None:
        log.warning("the fit worker's warm-up failed: %s", future.exception())
