"""Fits as jobs: each one's progress through the fit's stages, kept in memory and sent live."""

from __future__ import annotations

import itertools
import threading
from collections import OrderedDict
from dataclasses import dataclass, replace
from typing import Any, Literal

from app.service.live_messages import Publish, fit_message

KEPT_JOBS = 100
FitJobStatus = Literal["running", "done", "failed"]


@dataclass(frozen=True)
class FitJob:
    """One fit's progress: its place in the queue, its stage, stages done of all, then the model
    or the error. queue_position: 1 for the next fit to run, None once it runs."""

    id: int
    status: FitJobStatus
    stage: str
    done: int
    total: int
    model_id: int | None = None
    error: str | None = None
    error_field: str | None = None  # the request field a failed fit names
    queue_position: int | None = None


class FitJobs:
    """The newest `KEPT_JOBS` fit jobs. Each change is published to WS /api/live (a fit
    message, app.service.live_messages); updates come from the fit worker's reader thread."""

    def __init__(self, publish: Publish, kept: int = KEPT_JOBS) -> None:
        self._publish = publish
        self._kept = kept
        self._jobs: OrderedDict[int, FitJob] = OrderedDict()
        self._ids = itertools.count(1)
        self._lock = threading.Lock()

    def create(self, queue_position: int | None = None) -> FitJob:
        """A new job, "queued" (at `queue_position` of the fits waiting)."""
        with self._lock:
            job = FitJob(
                next(self._ids),
                status="running",
                stage="queued",
                done=0,
                total=0,
                queue_position=queue_position,
            )
            self._jobs[job.id] = job
            while len(self._jobs) > self._kept:
                self._jobs.popitem(last=False)
        self._publish(fit_message(job))
        return job

    def get(self, job_id: int) -> FitJob | None:
        return self._jobs.get(job_id)

    def progress(self, job_id: int) -> JobProgress:
        """The Progress that the fit of this job reports to."""
        return JobProgress(self, job_id)

    def finish(self, job_id: int, model_id: int) -> FitJob | None:
        return self.update(
            job_id, status="done", stage="stored", model_id=model_id, queue_position=None
        )

    def fail(self, job_id: int, error: str, field: str | None = None) -> FitJob | None:
        return self.update(
            job_id,
            status="failed",
            stage="failed",
            error=error,
            error_field=field,
            queue_position=None,
        )

    def update(self, job_id: int, **changes: Any) -> FitJob | None:
        with self._lock:
            job = self._jobs.get(job_id)
            if job is None:
                return None
            if job.status != "running":  # a late progress report after the end changes nothing
                return job
            if changes.get("status") == "done":
                changes["done"] = job.total
            job = self._jobs[job_id] = replace(job, **changes)
        self._publish(fit_message(job))
        return job


class JobProgress:
    """A fit's progress reports (see app.progress.Progress) as updates of its job."""

    def __init__(self, jobs: FitJobs, job_id: int) -> None:
        self._jobs = jobs
        self._job_id = job_id
        self._done = 0

    def start(self, phase: str, total: int) -> None:
        self._done = 0
        self._jobs.update(self._job_id, stage=phase, done=0, total=total)

    def advance(self, steps: int = 1, stage: str | None = None) -> None:
        self._done += steps
        changes: dict[str, Any] = {"done": self._done}
        if stage is not None:
            changes["stage"] = stage
        self._jobs.update(self._job_id, **changes)
