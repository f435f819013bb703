"""Commands from many threads against a loop at full simulator speed: every run the service stores
is the loop's program once, recorded whole, and ended; none is lost, doubled or left running."""

from __future__ import annotations

import itertools
import math
import random
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from app.config import Settings
from app.control.events import LoopEvent, ProgramEnded, RevolutionEvent
from app.control.programs import Program
from app.main import create_app
from app.service.broadcast import Broadcaster
from app.service.run_state import RunState
from app.storage.models import Run, TransitionRow
from tests.api.utils import TEST_ACCESS, operator_client, wait_for_mode
from tests.waiting import wait_until

pytestmark = [pytest.mark.slow, pytest.mark.timeout(600)]

ROUNDS = 1000
THREADS = 4
LISTENER_PAUSE_S = 0.002


class ProgramLedger:
    """The loop's own account, from its events: each program's revolutions and its ends."""

    def __init__(self) -> None:
        self.revolutions: Counter[int] = Counter()
        self.ends: Counter[int] = Counter()
        self._programs: list[Program] = []  # kept, so that no id is reused

    def __call__(self, event: LoopEvent) -> None:  # the loop calls it holding its lock
        if isinstance(event, RevolutionEvent) and event.program is not None:
            self.revolutions[id(event.program)] += not event.settling
        elif isinstance(event, ProgramEnded):
            self.ends[id(event.program)] += 1
            self._programs.append(event.program)


def command(client: TestClient, policy_ids: list[int], rng: random.Random) -> int:
    """One round: activate a policy (a live switch when control runs), stop, or start control."""
    choice = rng.randrange(3)
    if choice == 0:
        return client.post(f"/api/policies/{rng.choice(policy_ids)}/activate").status_code
    if choice == 1:
        return client.post("/api/rig/stop").status_code
    body = {"policy_id": rng.choice(policy_ids)}
    return client.post("/api/runs/control", json=body).status_code


def test_activate_stop_and_start_from_many_threads_lose_and_double_no_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    settings = Settings(
        db_url=f"sqlite:///{tmp_path / 'gyre.db'}",
        sim_speed=math.inf,
        fit_warm_up=False,
        frontend_dir=tmp_path / "no-frontend",
        record_max_backlog=1_000_000,  # the recorder may fall behind here; it must not e-stop
        **TEST_ACCESS,
    )
    ledger = ProgramLedger()
    shown: dict[int, RunState] = {}  # each run as the service last published it
    publish = Broadcaster.publish

    def keep_runs(broadcaster: Broadcaster, message: dict[str, Any]) -> None:
        if message["type"] == "run":
            shown[message["run"].id] = message["run"]
        elif message["type"] == "revolution":
            # A slow listener: the loop holds its lock at each boundary for a while, so commands
            # meet the run swap there often (no clock: only more interleavings).
            time.sleep(LISTENER_PAUSE_S)
        publish(broadcaster, message)

    monkeypatch.setattr(Broadcaster, "publish", keep_runs)
    with operator_client(create_app(settings)) as client:
        rig = client.app.state.rig
        rig.loop.subscribe(ledger)
        policy_ids = [
            client.post("/api/policies", json=body).json()["id"]
            for body in (
                {"kind": "constant", "action": "a1"},
                {"kind": "constant", "action": "a0"},
                {"kind": "threshold", "theta": 20.0},
            )
        ]
        rounds = itertools.count()
        answers: list[int] = []  # status codes (list.append is atomic)
        failures: list[BaseException] = []

        def commander(seed: int) -> None:
            rng = random.Random(seed)
            try:
                while next(rounds) < ROUNDS:
                    answers.append(command(client, policy_ids, rng))
            except BaseException as error:  # reported on the test's thread
                failures.append(error)

        threads = [threading.Thread(target=commander, args=(seed,)) for seed in range(THREADS)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        assert not failures, failures
        statuses = Counter(answers)
        assert set(statuses) <= {200, 201, 409}, statuses
        assert statuses[201] > 0 and statuses[200] > 0

        client.post("/api/rig/stop")
        wait_for_mode(client, "idle")
        wait_until(lambda: rig.recorder.backlog == 0, what="the recorder to catch up", timeout_s=60)
        status = client.get("/api/rig").json()
        assert status["run"] is None and status["mode"] == "idle"
        assert rig.loop.program is None
        with client.app.state.session_factory() as session:
            runs = session.scalars(select(Run).order_by(Run.id)).all()
            transitions = dict(
                session.execute(
                    select(TransitionRow.run_id, func.count()).group_by(TransitionRow.run_id)
                ).all()
            )
            indexes = dict(
                session.execute(
                    select(TransitionRow.run_id, func.max(TransitionRow.index)).group_by(
                        TransitionRow.run_id
                    )
                ).all()
            )

    # What the live stream told its viewers: every run it showed is stored, and ended as stored.
    assert sorted(shown) == [run.id for run in runs]
    assert {run.id: (run.status, run.revolutions_done) for run in runs} == {
        run_id: (run.status, run.revolutions_done) for run_id, run in shown.items()
    }
    assert len(runs) >= statuses[201]  # every start, and each live switch, is a run
    left_running = [run.id for run in runs if run.status == "running" or run.ended_at is None]
    assert left_running == []
    # Each stored run was the loop's program exactly once: as many programs ended as runs stored.
    assert sorted(ledger.ends.values()) == [1] * len(runs)
    # Every revolution of a program is one transition of one run, indexed 0 … n − 1.
    for run in runs:
        assert transitions.get(run.id, 0) == run.revolutions_done, run.id
        assert indexes.get(run.id, -1) == run.revolutions_done - 1, run.id
    assert sorted(run.revolutions_done for run in runs) == sorted(
        ledger.revolutions[program] for program in ledger.ends
    )
