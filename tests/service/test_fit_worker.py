"""The fit worker: a job's errors reach the caller; a dead worker is replaced for the next job."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from functools import partial
from pathlib import Path

import psutil
import pytest

from app.config import Settings
from app.main import create_app
from app.service.fit_process import WORKER_NICENESS
from app.service.fit_worker import FitWorker, FitWorkerCrashed
from tests.apart import run_apart
from tests.api.utils import TEST_ACCESS, operator_client
from tests.waiting import PATIENCE_S


async def crash_then_fit(worker: FitWorker) -> float:
    with pytest.raises(FitWorkerCrashed, match="restarted"):
        await worker.run(partial(os._exit, 1))  # the worker process dies mid-job
    return await worker.run(partial(math.sqrt, 16.0))


def test_a_crashed_worker_is_replaced_and_the_next_fit_runs() -> None:
    worker = FitWorker()
    try:
        assert run_apart(crash_then_fit(worker)) == 4.0
        with pytest.raises(ValueError, match="math domain error"):
            run_apart(worker.run(partial(math.sqrt, -1.0)))
    finally:
        worker.shutdown()


def test_warm_up_starts_the_worker_at_once_and_the_first_job_runs_in_it() -> None:
    worker = FitWorker()
    try:
        worker.warm_up()
        started = {child.pid for child in psutil.Process().children()}
        assert run_apart(worker.run(os.getpid)) in started
    finally:
        worker.shutdown()


def test_the_worker_runs_nicer_than_the_server() -> None:
    """A fit must not take the CPU from the server's threads (the control loop waits for them
    to release the GIL)."""
    worker = FitWorker()
    try:
        pid = run_apart(worker.run(os.getpid))
        assert psutil.Process(pid).nice() >= min(19, psutil.Process().nice() + WORKER_NICENESS)
    finally:
        worker.shutdown()


class Recorded:
    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def start(self, phase: str, total: int) -> None:
        self.calls.append(("start", phase, total))

    def advance(self, steps: int = 1, stage: str | None = None) -> None:
        self.calls.append(("advance", steps, stage))


def reporting_job(progress) -> int:
    progress.start("count", 2)
    progress.advance(stage="one")
    progress.advance(stage="two")
    return os.getpid()


def test_every_progress_report_of_a_job_reaches_the_caller_before_its_result() -> None:
    worker = FitWorker()
    recorded = Recorded()
    try:
        pid = run_apart(worker.run(reporting_job, recorded))
    finally:
        worker.shutdown()
    assert pid != os.getpid()
    assert recorded.calls == [("start", "count", 2), ("advance", 1, "one"), ("advance", 1, "two")]


def test_the_server_answers_once_its_fit_worker_is_warm(tmp_path: Path) -> None:
    """So that the first fit after start-up is as fast as the later ones."""
    settings = Settings(
        db_url=f"sqlite:///{tmp_path / 'gyre.db'}",
        fit_warm_up=True,
        frontend_dir=tmp_path / "no-frontend",
        **TEST_ACCESS,
    )
    app = create_app(settings)
    with operator_client(app) as client:
        assert client.get("/api/rig").status_code == 200
        warming = app.state.fit_worker.warming
        assert warming.done() and warming.exception() is None


def test_the_worker_ends_when_its_server_is_killed(tmp_path: Path) -> None:
    """SIGKILL tells the worker nothing; it must not live on as an orphan holding its memory."""
    script = (
        "import time\n"
        "from app.service.fit_worker import FitWorker\n"
        "worker = FitWorker()\n"
        "worker.warm_up()\n"
        "worker.warming.result()\n"
        "print('warm', flush=True)\n"
        "time.sleep(600)\n"
    )
    server = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        assert server.stdout.readline().strip() == "warm"
        (worker,) = [
            child
            for child in psutil.Process(server.pid).children(recursive=True)
            if "LokyProcess" in " ".join(child.cmdline())
        ]
    finally:
        server.kill()
        server.wait()
    worker.wait(timeout=PATIENCE_S)  # psutil.TimeoutExpired if it lives on
    assert not worker.is_running()
