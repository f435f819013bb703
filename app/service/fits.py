"""Fits as bounded jobs: queued without their data, run one at a time in the fit worker, joined
when identical, and stored with their provenance. No database session outlives a short read or
write: none is open while a fit waits in the queue or runs in the worker."""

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
from starlette.concurrency import run_in_threadpool

from app.learning.errors import FitInputError
from app.learning.fit import FittedModel, fit_model
from app.learning.grounding import GroundingMethod
from app.learning.jsonable import finite_or_none
from app.learning.transitions import TransitionSet
from app.service.fit_jobs import FitJob, FitJobs
from app.service.fit_worker import FitWorker, FitWorkerCrashed
from app.storage import queries
from app.storage.models import ModelRow
from app.storage.provenance import code_version, transitions_digest
from app.vision.features import MissingFeature, feature_columns

log = logging.getLogger(__name__)
# Retry-After before any fit has ended: about one fit of 200 000 transitions (8 s alone,
# benchmarks/fit_scale.py), the usual size of a lab's data.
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
        session_factory: sessionmaker,
        worker: FitWorker,
        jobs: FitJobs,
        max_queued: int,
        max_transitions: int,
    ) -> None:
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
        extents = await run_in_threadpool(self._extents, request.run_ids)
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
        return await asyncio.shield(self._outcomes[job_id])

    async def model(self, model_id: int) -> ModelRow:
        return await run_in_threadpool(self._read_model, model_id)

    def job(self, job_id: int) -> FitJob | None:
        return self._jobs.get(job_id)

    def _extents(self, run_ids: tuple[int, ...]) -> dict[int, tuple[int, int]]:
        with self._session_factory() as session:
            extents = queries.transition_extents(session, run_ids)
        missing = sorted(set(run_ids) - set(extents))
        if missing:
            raise RunsNotFound(missing)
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
        try:
            transitions = await run_in_threadpool(self._transitions, queued)
            fitted = await self._fit(queued.request, transitions, job_id)
            digest = await run_in_threadpool(transitions_digest, transitions)
            read = {"count": len(transitions), "sha256": digest}
            del transitions  # the next fit's transitions must not meet these in memory
            model_id = await run_in_threadpool(self._store, queued.request, fitted, read)
        except FitError as error:
            self._end(job_id, error)
        except Exception as error:  # the job must end, whatever went wrong
            log.exception("fit job %d failed", job_id)
            self._end(job_id, FitNotRun(f"the fit failed: {error}"))
        else:
            self._end(job_id, model_id)

    def _transitions(self, queued: _Queued) -> TransitionSet:
        request = queued.request
        with self._session_factory() as session:
            try:
                return queries.transition_set(
                    session, request.run_ids, request.features, queued.up_to
                )
            except MissingFeature as error:
                raise FitRefused("features", str(error)) from None

    async def _fit(
        self, request: FitRequest, transitions: TransitionSet, job_id: int
    ) -> FittedModel:
        fit = partial(
            fit_model,
            transitions,
            request.alpha,
            request.n_states,
            request.method,
            request.seeds,
            features=feature_columns(request.features),
        )
        try:
            return await self._worker.run(fit, self._jobs.progress(job_id))
        except FitInputError as error:
            field = REQUEST_FIELD.get(error.field, error.field)
            raise FitRefused(field, str(error)) from None
        except ValueError as error:  # the recorded data itself (say, non-finite features)
            raise FitRefused("run_ids", str(error)) from None
        except FitWorkerCrashed as error:
            raise FitNotRun(str(error)) from None

    def _store(self, request: FitRequest, fitted: FittedModel, read: dict[str, Any]) -> int:
        """Store the model with its provenance: the code, the request, the transitions read."""
        provenance = {"gyre": code_version(), "inputs": request.inputs(), "transitions": read}
        with self._session_factory.begin() as session:
            row = ModelRow(
                run_ids=list(request.run_ids),
                rigs=queries.rigs_of(session, request.run_ids),
                alpha=request.alpha,
                n_states=request.n_states,
                method=request.method,
                seeds=list(request.seeds),
                transitions_used=fitted.n_transitions,
                theta=finite_or_none(fitted.theta),
                r_hat=finite_or_none(fitted.r_hat),
                fit=fitted.to_dict(),
                provenance=provenance,
            )
            session.add(row)
            session.flush()
            return row.id

    def _read_model(self, model_id: int) -> ModelRow:
        with self._session_factory() as session:
            row = session.get(ModelRow, model_id)
            assert row is not None, f"model {model_id} was stored"
            return row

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
