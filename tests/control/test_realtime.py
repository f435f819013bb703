"""Real-time scheduling of the loop thread: granted where the OS allows it, refused with words."""

import math
import os
import threading

import pytest

from app.control import realtime
from app.control.clock import SimulatedClock
from app.control.loop import MIN_FIFO_PERIOD_S, ControlLoop
from app.control.realtime import request_fifo
from app.rig.config import ActionsSection
from hardware.sim.rig import build_sim_rig
from tests.waiting import wait_until


def fifo_allowed() -> bool:
    """Whether this process may use SCHED_FIFO (root, or CAP_SYS_NICE; CI runs as root)."""
    outcome: list[bool] = []

    def attempt() -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
            outcome.append(True)
        except OSError:
            outcome.append(False)

    thread = threading.Thread(target=attempt)  # a thread of its own: the test's stays normal
    thread.start()
    thread.join()
    return outcome[0]


needs_fifo = pytest.mark.skipif(
    not hasattr(os, "sched_setscheduler") or not fifo_allowed(),
    reason="SCHED_FIFO needs CAP_SYS_NICE",
)


def test_a_refused_request_leaves_the_thread_normal_and_says_why(monkeypatch):
    def refuse(*_args):
        raise PermissionError(1, "Operation not permitted")

    warnings: list[str] = []
    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    # The module's own logger, not caplog: an earlier test's logging set-up may have disabled it.
    monkeypatch.setattr(realtime.log, "warning", lambda text, *args: warnings.append(text % args))
    scheduling = request_fifo(20)
    assert scheduling == (
        "normal (SCHED_FIFO 20 refused: Operation not permitted; needs CAP_SYS_NICE)"
    )
    assert len(warnings) == 1 and "normal priority" in warnings[0]


def scheduling_of_a_loop_at(speed: float) -> tuple[str, int]:
    """How a started loop at sim `speed` words its thread's scheduling, and the policy its
    thread really has (read on it, by a listener of its ticks)."""
    rig = build_sim_rig(seed=1)
    clock = SimulatedClock(0.09, rig.advance, speed=speed)
    loop = ControlLoop(rig.servo, rig.camera, clock, ActionsSection().build())
    policies: list[int] = []
    loop.subscribe(lambda _event: policies.append(os.sched_getscheduler(0)))  # on the loop thread
    loop.start(fifo_priority=10)
    try:
        wait_until(lambda: policies, what="a tick")
        return loop.stats().scheduling, policies[-1]
    finally:
        loop.close()


@needs_fifo
@pytest.mark.parametrize("speed", [1.0, 20.0])
def test_a_loop_at_real_time_or_sped_up_with_sleep_between_ticks_runs_on_sched_fifo(speed):
    assert scheduling_of_a_loop_at(speed) == ("SCHED_FIFO 10", os.SCHED_FIFO)
    assert os.sched_getscheduler(0) != os.SCHED_FIFO  # the caller's thread is left alone


@needs_fifo
@pytest.mark.parametrize("speed", [math.inf, 0.09 / MIN_FIFO_PERIOD_S * 1.01])
def test_a_loop_whose_ticks_follow_each_other_stays_on_the_normal_scheduler(speed):
    """Unpaced, or paced faster than MIN_FIFO_PERIOD_S, it would hold a core at that priority."""
    assert scheduling_of_a_loop_at(speed) == ("normal", os.SCHED_OTHER)
