"""The process that runs model fits, away from the event loop and the control-loop thread."""

from __future__ import annotations

import asyncio
import itertools
import logging
import threading
from collections.abc import Callable
from concurrent.futures import Future
from concurrent.futures.process import BrokenProcessPool
from functools import partial
from typing import TypeVar

from loky import ProcessPoolExecutor
from loky.backend.context import get_context

from app.progress import Progress
from app.service.fit_process import reporting, start_worker, warm_up_fit

T = TypeVar("T")
log = logging.getLogger(__name__)
# loky starts a fresh interpreter (fork and exec, never a fork of the server's threads) without
# running the parent's main module: the worker imports the fit's code, not `gyre` and the server.
LOKY = get_context("loky")


class FitWorkerCrashed(RuntimeError):
    """The worker process died during a job (killed, out of memory); a new one is ready."""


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
    """One worker process, started again if it dies, so that one crashed fit does not break every
    fit after it.

    A job may report progress: its calls reach the caller's Progress on a reader thread.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._reports = LOKY.Queue()
        self._listeners: dict[int, _Listener] = {}
        self._keys = itertools.count()
        self.warming: Future[None] | None = None  # warm_up's future
        self._reader = threading.Thread(target=self._read_reports, name="fit-progress", daemon=True)
        self._reader.start()
        self._pool = self._new_pool()

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=1,
            context=LOKY,
            initializer=start_worker,
            initargs=(self._reports,),
        )

    def warm_up(self) -> None:
        """Start the worker process and run `warm_up_fit` in it; `until_warm` waits for it."""
        self.warming = self._pool.submit(warm_up_fit)
        self.warming.add_done_callback(_log_warm_up_failure)

    async def until_warm(self, timeout_s: float) -> None:
        """Return once the warm-up has ended (at once without one), or after `timeout_s`."""
        if self.warming is None:
            return
        warming = asyncio.wrap_future(self.warming)
        await asyncio.wait({warming}, timeout=timeout_s)
        if not warming.done():
            log.warning("the fit worker is not warm after %.0f s; serving anyway", timeout_s)
            warming.cancel()  # stop waiting; a warm-up already running carries on in the worker

    async def run(self, job: Callable[..., T], progress: Progress | None = None) -> T:
        """The job's result; its own exceptions propagate, a dead worker is FitWorkerCrashed.

        With `progress`, the job is called with a `progress=` argument whose reports reach it.
        """
        pool = self._pool
        key = next(self._keys)
        loop = asyncio.get_running_loop()
        if progress is not None:
            listener = self._listeners[key] = _Listener(progress, loop)
            job = partial(reporting, key, job)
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
                broken.shutdown(wait=False, kill_workers=True)
                self._pool = self._new_pool()

    def shutdown(self) -> None:
        self._pool.shutdown(kill_workers=True)  # a fit in progress is not waited for
        self._reports.put(None)
        self._reader.join(timeout=5.0)


def _log_warm_up_failure(future: Future) -> None:
    if not future.cancelled() and future.exception() is not None:
        log.warning("the fit worker's warm-up failed: %s", future.exception())
