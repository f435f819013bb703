"""The paper's experiment as a server-side job: one at a time per server, on the simulated rig's
physics offline, in a worker process of its own (niced, like the fit worker's), its progress and
findings stored as each step completes (app.service.experiment_task) so that it outlives the page
that started it. Its numbers are `gyre reproduce`'s for the same seed and size."""

from __future__ import annotations

import asyncio
import logging
from dataclasses import asdict, dataclass
from datetime import datetime
from functools import partial
from typing import Any, Literal

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from app.experiments.reproduce import (
    QUICK,
    TABLE1_COLUMNS,
    PolicyLine,
    ReproduceSettings,
    figure3_policies,
    table1_rows,
)
from app.experiments.runs import MAX_SEED
from app.rig.config import RigConfig
from app.service.errors import Conflict, NotFound
from app.service.experiment_task import json_safe, run_and_store
from app.service.fit_worker import FitWorker, FitWorkerCrashed
from app.storage import queries
from app.storage.experiments import SERVER_STOPPED
from app.storage.models import ExperimentRow, utc_now
from app.storage.provenance import code_version

log = logging.getLogger(__name__)
ExperimentSize = Literal["quick", "paper"]
ExperimentStatus = Literal["running", "done", "failed", "cancelled"]
# `gyre reproduce --quick` and `gyre reproduce`.
SIZES: dict[ExperimentSize, ReproduceSettings] = {"quick": QUICK, "paper": ReproduceSettings()}
CANCELLED = "cancelled by the operator"


@dataclass(frozen=True)
class ExperimentRequest:
    """Which experiment: `seed` of 0 … MAX_SEED (each run's rig seed stays 32-bit), its size."""

    seed: int
    size: ExperimentSize

    def __post_init__(self) -> None:
        if not 0 <= self.seed <= MAX_SEED:
            raise ValueError(f"seed must be 0 … {MAX_SEED}")
        if self.size not in SIZES:
            raise ValueError(f"size must be one of {sorted(SIZES)}")


@dataclass(frozen=True)
class ExperimentState:
    """A stored experiment as the API shows it: the row, Table 1's cells and Figure 3's lines."""

    id: int
    rig: str
    status: ExperimentStatus
    size: ExperimentSize
    seed: int
    settings: dict[str, Any]
    created_at: datetime
    ended_at: datetime | None
    stage: str
    done: int
    total: int
    stages: list[dict[str, Any]]
    error: str | None
    model_ids: list[int | None]
    policy_ids: list[int | None]
    results: dict[str, Any]
    table1_columns: tuple[str, ...]
    table1_rows: list[list[str]]
    figure3: list[PolicyLine]

    @classmethod
    def of(cls, row: ExperimentRow) -> ExperimentState:
        results = row.results
        started = bool(results.get("alphas"))  # before its first step, nothing to show
        return cls(
            id=row.id,
            rig=row.rig,
            status=row.status,  # type: ignore[arg-type]  # one of ExperimentStatus, stored
            size=row.size,  # type: ignore[arg-type]
            seed=row.seed,
            settings=row.settings,
            created_at=row.created_at,
            ended_at=row.ended_at,
            stage=row.stage,
            done=row.done,
            total=row.total,
            stages=row.stages,
            error=row.error,
            model_ids=row.model_ids,
            policy_ids=row.policy_ids,
            results=results,
            table1_columns=TABLE1_COLUMNS,
            table1_rows=table1_rows(results) if started else [],
            figure3=figure3_policies(results) if started else [],
        )


class ExperimentService:
    """Starts experiments, one at a time, and ends them: done, failed (with why), or cancelled.

    On a real rig it refuses: the experiment simulates the rig, where each of its evaluations
    (1000 revolutions from rest, for every policy and fixed threshold) would hold the arm 12
    minutes, hours in all; `gyre reproduce` runs it anywhere."""

    def __init__(
        self, db_url: str, session_factory: sessionmaker, rig_name: str, config: RigConfig
    ) -> None:
        self._db_url = db_url  # the worker stores through its own engine
        self._session_factory = session_factory
        self._rig_name = rig_name
        self._config = config
        self._lock = asyncio.Lock()
        self._worker: FitWorker | None = None  # started with the first experiment
        self._task: asyncio.Task | None = None
        self._running: int | None = None
        self._cancelling = False

    async def start(self, request: ExperimentRequest) -> ExperimentState:
        """The new experiment, running; Conflict on a real rig or while another one runs."""
        if self._config.kind != "sim":
            raise Conflict(
                f"this server drives the real rig {self._rig_name!r}: the experiment runs on "
                "the simulated rig only (its evaluations would take the arm hours: 12 min each); "
                "run `gyre reproduce` or a server on the simulated rig"
            )
        async with self._lock:
            if self._running is not None:
                raise Conflict(
                    f"experiment {self._running} is running; one at a time per server "
                    "(wait for it, or cancel it)"
                )
            row = await asyncio.to_thread(self._create, request)
            self._running = row.id
            self._cancelling = False
            self._task = asyncio.get_running_loop().create_task(self._run(row.id, request))
        return ExperimentState.of(row)

    async def cancel(self, experiment_id: int) -> ExperimentState:
        """End the running experiment now (its worker process is killed): "cancelled". What it
        stored stays: the models and policies of the α it fitted, the results so far."""
        async with self._lock:
            if self._running != experiment_id:
                state = await asyncio.to_thread(self._read, experiment_id)  # NotFound
                raise Conflict(f"experiment {experiment_id} is {state.status}, not running")
            self._cancelling = True
            task = self._task
            await self._stop_worker()
        if task is not None:
            await asyncio.gather(task, return_exceptions=True)
        return await asyncio.to_thread(self._read, experiment_id)

    async def stop(self) -> None:
        """The server stops: the running experiment ends failed, its worker process killed."""
        task, running = self._task, self._running
        if task is not None:
            task.cancel()
            await asyncio.gather(task, return_exceptions=True)
        await self._stop_worker()
        if running is not None:
            await asyncio.to_thread(self._end, running, "failed", SERVER_STOPPED)

    def _create(self, request: ExperimentRequest) -> ExperimentRow:
        settings = SIZES[request.size]
        provenance = {
            "gyre": code_version(),
            "rig_name": self._rig_name,
            "rig_file": self._config.model_dump(mode="json"),
        }
        with self._session_factory.begin() as session:
            row = ExperimentRow(
                rig=self._rig_name,
                status="running",
                size=request.size,
                seed=request.seed,
                settings=json_safe(asdict(settings)),
                stage="starting",
                stages=[],
                results={},
                model_ids=[],
                policy_ids=[],
                provenance=provenance,
            )
            session.add(row)
            session.flush()
            return row

    async def _run(self, experiment_id: int, request: ExperimentRequest) -> None:
        job = partial(
            run_and_store,
            self._db_url,
            experiment_id,
            request.seed,
            SIZES[request.size],
            self._config,
        )
        if self._worker is None:
            self._worker = FitWorker()
        status: ExperimentStatus = "done"
        reason = None
        try:
            await self._worker.run(job)
        except asyncio.CancelledError:  # the server stops: stop() ends it
            raise
        except Exception as error:  # killed by cancel(), or died, or the experiment's own
            if self._cancelling:
                status, reason = "cancelled", CANCELLED
            elif isinstance(error, FitWorkerCrashed):
                status = "failed"
                reason = "the experiment's worker process died (killed, or out of memory)"
            else:
                log.exception("experiment %d failed", experiment_id)
                status, reason = "failed", f"the experiment failed: {error}"[:500]
        await asyncio.to_thread(self._end, experiment_id, status, reason)
        self._running = None

    def _end(self, experiment_id: int, status: ExperimentStatus, error: str | None) -> None:
        with self._session_factory.begin() as session:
            row = session.get(ExperimentRow, experiment_id)
            if row is not None and row.status == "running":
                row.status, row.error, row.ended_at = status, error, utc_now()

    async def _stop_worker(self) -> None:
        """Kill the worker process and the experiment it runs; the next one starts another."""
        worker, self._worker = self._worker, None
        if worker is not None:
            await asyncio.to_thread(worker.shutdown)

    def _read(self, experiment_id: int) -> ExperimentState:
        with self._session_factory() as session:
            return experiment_state(session, experiment_id)


def experiment_state(session: Session, experiment_id: int) -> ExperimentState:
    row = session.get(ExperimentRow, experiment_id)
    if row is None:
        raise NotFound(f"experiment {experiment_id} not found")
    return ExperimentState.of(row)


def experiment_page(session: Session, offset: int, limit: int) -> tuple[int, list[ExperimentState]]:
    """Every rig's experiments, newest first, and how many there are."""
    statement = select(ExperimentRow).order_by(ExperimentRow.id.desc())
    total, rows = queries.page(session, statement, offset=offset, limit=limit)
    return total, [ExperimentState.of(row) for row in rows]
