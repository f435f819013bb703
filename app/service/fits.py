"""Fits as bounded jobs: queued without their data, run one at a time in the fit worker (which
reads the transitions and stores the model, app.service.fit_task), joined when identical. The
server's sessions here are short reads: none is open while a fit waits or runs."""

from __future__ import annotations

import asyncio
import collections
import dataclasses
import logging
import math
import time
from dataclasses import dataclass
from functools import partial
from typing import Any

from sqlalchemy.orm import sessionmaker

from app.learning.errors import FitInputError
from app.learning.grounding import GroundingMethod
from app.service import catalog
from app.service.fit_jobs import FitJob, FitJobs
from app.service.fit_task import fit_and_store
from app.service.fit_worker import FitWorker, FitWorkerCrashed
from app.service.stored import StoredModel
from app.storage import queries
from app.vision.features import MissingFeature

log = logging.getLogger(__name__)
# Retry-After before any fit has ended: a generous bound on one fit of 200 000 transitions, the
# usual size of a lab's data (benchmarks/fit_scale.py times it); later ones use the last fit's.
FIRST_RETRY_AFTER_S = 10
# fit_model's parameters that are not request fields of the same name.
REQUEST_FIELD = {"transitions": "run_ids"}


@dataclass(frozen=True)
class FitRequest:
    """What to fit: the runs, α, N_s, the grounding, its seeds and the state's features."""

    run_ids: tuple[int, ...]
    alpha: float
    n_states: int = 10
    method: GroundingMethod = "kmeans"
    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    features: tuple[str, ...] = ("h_bar",)

    def inputs(self) -> dict[str, Any]:
        """The request as JSON, as the model's provenance records it."""
        fields = dataclasses.asdict(self).items()
        return {name: list(v) if isinstance(v, tuple) else v for name, v in fields}


class FitError(Exception):
    """A fit that is refused or did not end with a model."""


class RunsNotFound(FitError):
    def __init__(self, missing: list[int]) -> None:
        super().__init__(f"runs {missing} not found")


class FitRefused(FitError):
    """The fit cannot be made from these runs; `field` is the request field it is about."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


class FitQueueFull(FitError):
    """GYRE_MAX_QUEUED_FITS fits already wait; one more may in about `retry_after_s`."""

    def __init__(self, waiting: int, retry_after_s: int) -> None:
        super().__init__(
            f"{waiting} fits are waiting, the most GYRE_MAX_QUEUED_FITS allows; "
            f"try again in {retry_after_s} s"
        )
        self.retry_after_s = retry_after_s


class FitNotRun(FitError):
    """The fit ended without a model: its worker died, or the server is stopping."""


# A fit's identity: the request, and per run (id, transitions recorded, last index).
FitKey = tuple[FitRequest, tuple[tuple[int, int, int], ...]]


@dataclass
class _Queued:
    request: FitRequest
    up_to: dict[int, int]
    outcome: asyncio.Future[int]  # the stored model's id, or the FitError


class FitService:
    """Takes fits, queues at most `max_queued` of them, and runs them one after another.

    A fit identical to one waiting, running or done (the same request on the same transitions)
    joins it: the same job, the same model. A fit's transitions are read when it starts, not
    when it is queued, so a waiting fit holds its request only.
    """

    def __init__(
        self,
        db_url: str,
        session_factory: sessionmaker,
        worker: FitWorker,
        jobs: FitJobs,
        max_queued: int,
        max_transitions: int,
    ) -> None:
        self._db_url = db_url  # the worker reads and stores through its own engine
        self._session_factory = session_factory
        self._worker = worker
        self._jobs = jobs
        self._max_queued = max_queued
        self._max_transitions = max_transitions
        self._waiting: collections.deque[int] = collections.deque()
        self._queued: dict[int, _Queued] = {}
        self._outcomes: dict[int, asyncio.Future[int]] = {}
        self._by_key: dict[FitKey, int] = {}
        self._last_fit_s: float | None = None
        self._wake = asyncio.Event()
        self._runner: asyncio.Task | None = None

    def start(self) -> None:
        """Run the queue on the running event loop."""
        self._runner = asyncio.get_running_loop().create_task(self._run_queue())

    async def stop(self) -> None:
        """Stop the queue; the fit running and those waiting end as FitNotRun."""
        if self._runner is not None:
            self._runner.cancel()
            await asyncio.gather(self._runner, return_exceptions=True)
        self._waiting.clear()
        for job_id in list(self._queued):
            self._end(job_id, FitNotRun("the server stopped before the fit ended"))

    async def submit(self, request: FitRequest) -> FitJob:
        """The fit's job: a new one in the queue, or the one an identical fit has.

        RunsNotFound, FitRefused (more than the transitions cap), FitQueueFull."""
        extents = await asyncio.to_thread(self._extents, request.run_ids, request.features)
        key: FitKey = (request, tuple((run, *extents[run]) for run in sorted(extents)))
        self._forget_ended()
        joined = self._joined(key)
        if joined is not None:
            return joined
        if len(self._waiting) >= self._max_queued:
            raise FitQueueFull(len(self._waiting), self._retry_after_s())
        job = self._jobs.create(queue_position=len(self._waiting) + 1)
        outcome = asyncio.get_running_loop().create_future()
        outcome.add_done_callback(_retrieved)
        self._queued[job.id] = _Queued(request, {run: e[1] for run, e in extents.items()}, outcome)
        self._outcomes[job.id] = outcome
        self._by_key[key] = job.id
        self._waiting.append(job.id)
        self._wake.set()
        return job

    async def model_id(self, job_id: int) -> int:
        """The id of the job's model once it is stored; its FitError if it fails. Cancelling the
        wait (a client gone) leaves the fit running for the others who wait on it."""
        outcome = self._outcomes.get(job_id)
        if outcome is None:  # forgotten since (the newest KEPT_JOBS are kept): done, if anything
            job = self._jobs.get(job_id)
            if job is None or job.model_id is None:
                raise FitNotRun(f"fit job {job_id} is no longer known")
            return job.model_id
        return await asyncio.shield(outcome)

    async def model(self, model_id: int) -> StoredModel:
        return await asyncio.to_thread(self._read_model, model_id)

    def job(self, job_id: int) -> FitJob | None:
        return self._jobs.get(job_id)

    def _extents(
        self, run_ids: tuple[int, ...], features: tuple[str, ...]
    ) -> dict[int, tuple[int, int]]:
        """Each run's (transitions, last index); the refusals a fit's request meets at once."""
        with self._session_factory() as session:
            extents = queries.transition_extents(session, run_ids)
            missing = sorted(set(run_ids) - set(extents))
            if missing:
                raise RunsNotFound(missing)
            try:
                queries.check_features(session, run_ids, features)
            except MissingFeature as error:
                raise FitRefused("features", str(error)) from None
        total = sum(count for count, _ in extents.values())
        if total > self._max_transitions:
            message = f"the runs hold {total} transitions, more than {self._max_transitions}"
            raise FitRefused("run_ids", message)
        return extents

    def _joined(self, key: FitKey) -> FitJob | None:
        """The job of an identical fit that is waiting, running or done (a failed one is not)."""
        job_id = self._by_key.get(key)
        job = None if job_id is None else self._jobs.get(job_id)
        return job if job is not None and job.status != "failed" else None

    def _forget_ended(self) -> None:
        """Drop the keys and outcomes of jobs that FitJobs no longer keeps, or that failed."""
        for key, job_id in list(self._by_key.items()):
            job = self._jobs.get(job_id)
            if job is None or job.status == "failed":
                del self._by_key[key]
        for job_id in list(self._outcomes):
            if self._jobs.get(job_id) is None and job_id not in self._queued:
                del self._outcomes[job_id]

    def _retry_after_s(self) -> int:
        """About when a place frees: the running fit ends within the last fit's duration."""
        if self._last_fit_s is None:
            return FIRST_RETRY_AFTER_S
        return max(1, math.ceil(self._last_fit_s))

    async def _run_queue(self) -> None:
        while True:
            await self._wake.wait()
            while self._waiting:
                job_id = self._waiting.popleft()
                for position, waiting_id in enumerate(self._waiting, start=1):
                    self._jobs.update(waiting_id, queue_position=position)
                started = time.monotonic()
                await self._run(job_id)
                self._last_fit_s = time.monotonic() - started
            self._wake.clear()

    async def _run(self, job_id: int) -> None:
        queued = self._queued[job_id]
        self._jobs.update(job_id, stage="reading transitions", queue_position=None)
        job = partial(fit_and_store, self._db_url, queued.request.inputs(), queued.up_to)
        try:
            model_id = await self._worker.run(job, self._jobs.progress(job_id))
        except FitInputError as error:
            self._end(job_id, FitRefused(REQUEST_FIELD.get(error.field, error.field), str(error)))
        except ValueError as error:  # the recorded data itself (say, non-finite features)
            self._end(job_id, FitRefused("run_ids", str(error)))
        except FitWorkerCrashed as error:
            self._end(job_id, FitNotRun(str(error)))
        except Exception as error:  # the job must end, whatever went wrong
            log.exception("fit job %d failed", job_id)
            self._end(job_id, FitNotRun(f"the fit failed: {error}"))
        else:
            self._end(job_id, model_id)

    def _read_model(self, model_id: int) -> StoredModel:
        with self._session_factory() as session:
            return catalog.model(session, model_id)

    def _end(self, job_id: int, outcome: int | FitError) -> None:
        queued = self._queued.pop(job_id, None)
        if isinstance(outcome, FitError):
            field = outcome.field if isinstance(outcome, FitRefused) else None
            self._jobs.fail(job_id, str(outcome), field)
        else:
            self._jobs.finish(job_id, outcome)
        if queued is None or queued.outcome.done():
            return
        if isinstance(outcome, FitError):
            queued.outcome.set_exception(outcome)
        else:
            queued.outcome.set_result(outcome)


def _retrieved(outcome: asyncio.Future[int]) -> None:
    """Mark a failed outcome seen: a job nobody waits on (POST /api/models/jobs) fails silently
    here and loudly in its job."""
    if not outcome.cancelled():
        outcome.exception()
