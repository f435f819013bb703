"""The control loop on the simulated rig: revolution bookkeeping, programs, e-stop and faults."""

import itertools
import math
import sys
import threading
import time

import pytest

from app.control.clock import SimulatedClock
from app.control.events import ProgramEnded, ProgramStatus
from app.control.loop import ControlLoop, LoopConflict
from app.control.programs import Mode, PolicyProgram, ScheduleProgram
from app.learning import ConstantPolicy
from app.rig.config import ActionsSection
from app.rig.simulate import Recording
from hardware.interfaces import Camera, DriverFault, Frame, JointLimits, ServoBus
from hardware.sim.camera import SceneStyle
from hardware.sim.rig import SimCameraSettings, build_sim_rig
from tests.waiting import PATIENCE_S, wait_until


class UnpluggableCamera(Camera):
    """Wraps a camera; while unplugged every read fails as a lost USB camera would."""

    def __init__(self, inner: Camera) -> None:
        self.inner = inner
        self.plugged = True

    def read_latest(self) -> Frame:
        if not self.plugged:
            raise DriverFault("no frame for 1.0 s")
        return self.inner.read_latest()

    def reconnect(self) -> None:
        if not self.plugged:
            raise DriverFault("camera not found")


def make_loop(camera_wrapper=None, style: SceneStyle | None = None):
    rig = build_sim_rig(seed=5, camera=SimCameraSettings(style=style or SceneStyle()))
    camera = camera_wrapper(rig.camera) if camera_wrapper else rig.camera
    clock = SimulatedClock(0.09, rig.advance, speed=math.inf)
    loop = ControlLoop(rig.servo, camera, clock, ActionsSection().build())
    recording = Recording()
    loop.subscribe(recording)
    return loop, recording, rig, camera


def test_each_revolution_is_eight_frames_of_one_action_and_chains_to_the_next():
    loop, recording, _, _ = make_loop()
    loop.run_revolutions(1)
    program = ScheduleProgram(["a1", "a1", "a0", "a1"])
    loop.start_program(program)
    loop.run_until_idle()
    revolutions = recording.of(program)
    assert [r.action for r in revolutions] == ["a1", "a1", "a0", "a1"]
    assert [r.index for r in revolutions] == [0, 1, 2, 3]
    for r in revolutions:
        assert len(r.frames) == 8 and {f.action for f in r.frames} == {r.action}
    for before, after in itertools.pairwise(revolutions):
        assert after.start == before.features
    assert recording.endings[-1].status is ProgramStatus.COMPLETED
    assert loop.mode is Mode.IDLE


def test_a_second_run_is_refused_while_one_is_on_and_stop_aborts_it():
    loop, recording, _, _ = make_loop()
    program = ScheduleProgram(["a1"] * 50)
    loop.start_program(program)
    with pytest.raises(LoopConflict, match="in progress"):
        loop.start_program(ScheduleProgram(["a0"]))
    loop.run_revolutions(3)
    loop.stop_program()
    loop.run_revolutions(2)
    ended = [e for e in recording.endings if e.program is program]
    assert ended and ended[0].status is ProgramStatus.ABORTED
    assert loop.mode is Mode.IDLE and ended[0].revolutions < 50


def test_a_replacement_takes_over_at_the_next_boundary_without_a_hold_between():
    loop, recording, _, _ = make_loop()
    loop.run_revolutions(1)  # a revolution at rest: the policy's first decision has an H̄
    first = PolicyProgram(ConstantPolicy(1), label="always a1")
    loop.start_program(first)
    loop.run_revolutions(3)
    with pytest.raises(LoopConflict, match="in progress"):
        loop.start_program(ScheduleProgram(["a0"]))
    second = PolicyProgram(ConstantPolicy(0), revolutions=2, label="always a0")
    loop.replace_program(second)
    with pytest.raises(LoopConflict, match="already queued"):
        loop.replace_program(ScheduleProgram(["a1"]))
    loop.run_until_idle()

    assert [(e.program, e.status, e.reason) for e in recording.endings] == [
        (first, ProgramStatus.COMPLETED, "replaced by always a0"),
        (second, ProgramStatus.COMPLETED, None),
    ]
    first_ran, second_ran = recording.of(first), recording.of(second)
    assert [r.action for r in first_ran] == ["a1"] * len(first_ran) and len(first_ran) >= 3
    assert [r.action for r in second_ran] == ["a0", "a0"]
    # Back to back: the revolution after the first program's last is the second's first.
    assert second_ran[0].start == first_ran[-1].features
    assert [r.index for r in second_ran] == [0, 1]


def test_an_estop_ends_a_queued_replacement_too_and_nothing_is_left_to_replace():
    loop, recording, _, _ = make_loop()
    with pytest.raises(LoopConflict, match="no running program"):
        loop.replace_program(ScheduleProgram(["a0"]))
    first, second = ScheduleProgram(["a1"] * 50), ScheduleProgram(["a0"] * 5)
    loop.start_program(first)
    loop.run_revolutions(2)
    loop.replace_program(second)
    loop.fault("servo fault: test")
    assert [(e.program, e.status) for e in recording.endings] == [
        (first, ProgramStatus.FAILED),
        (second, ProgramStatus.FAILED),
    ]
    assert recording.of(second) == []


def test_estop_holds_the_arm_and_refuses_motion_until_reset():
    loop, _, rig, _ = make_loop()
    loop.start_program(ScheduleProgram(["a1"] * 50))
    loop.run_revolutions(3)
    loop.estop()
    held = rig.servo.last_targets
    for _ in range(20):
        loop.tick()
        loop.clock.wait_next()
    assert rig.servo.last_targets == held and loop.mode is Mode.ESTOP
    with pytest.raises(LoopConflict, match="e-stop"):
        loop.start_program(ScheduleProgram(["a1"]))
    loop.reset()
    assert loop.mode is Mode.IDLE
    loop.start_program(ScheduleProgram(["a1"]))


def test_a_camera_fault_puts_the_rig_into_estop_without_raising():
    loop, recording, rig, camera = make_loop(UnpluggableCamera)
    program = ScheduleProgram(["a1"] * 50)
    loop.start_program(program)
    loop.run_revolutions(2)
    camera.plugged = False
    loop.tick()
    assert loop.mode is Mode.ESTOP and "camera fault" in loop.estop_reason
    failed = [e for e in recording.endings if isinstance(e, ProgramEnded)]
    assert failed[-1].status is ProgramStatus.FAILED
    targets = rig.servo.last_targets
    loop.tick()
    assert rig.servo.last_targets == targets
    with pytest.raises(DriverFault):
        loop.reset()
    camera.plugged = True
    loop.reset()
    assert loop.mode is Mode.IDLE


def test_a_policy_holds_when_the_ball_is_lost():
    """A revolution without a valid H̄ gives the policy nothing to decide on: hold (a0)."""
    desk = SceneStyle().desk_bgr
    loop, recording, _, _ = make_loop(style=SceneStyle(ball_bgr=desk))
    program = PolicyProgram(ConstantPolicy(1), revolutions=3)
    loop.start_program(program)
    loop.run_until_idle()
    assert all(not r.features.valid for r in recording.of(program))
    assert [r.action for r in recording.of(program)] == ["a0", "a0", "a0"]
    assert program.lost_ball_revolutions == 3


class LoggingServo(ServoBus):
    """A servo bus that only logs what it is told: targets, and releases."""

    def __init__(self) -> None:
        super().__init__(JointLimits())
        self.log: list[object] = []

    def _send(self, targets) -> None:
        self.log.append(targets)

    def release(self) -> None:
        self.log.append("release")


@pytest.mark.parametrize("release", [False, True])
def test_an_estop_from_a_listener_commands_nothing_more_and_releases_if_configured(release):
    rig = build_sim_rig(seed=5)
    servo = LoggingServo()
    clock = SimulatedClock(0.09, rig.advance, speed=math.inf)
    loop = ControlLoop(servo, rig.camera, clock, ActionsSection().build(), release_on_estop=release)
    program = ScheduleProgram(["a1"] * 10)

    def cannot_record(event):
        if getattr(event, "program", None) is program and hasattr(event, "features"):
            loop.fault("cannot record: database is locked")

    loop.subscribe(cannot_record)
    loop.start_program(program)
    for _ in range(40):  # five revolutions' worth of ticks
        loop.tick()
        clock.wait_next()
    assert loop.mode is Mode.ESTOP
    stopped_at = servo.log.index("release") if release else len(servo.log)
    assert servo.log[stopped_at + 1 :] == [] and "release" not in servo.log[:stopped_at]
    assert len([t for t in servo.log if t != "release"]) == 8  # the one a1 revolution recorded


def test_the_stats_follow_every_tick_though_they_are_computed_once_per_change():
    loop, _, _, _ = make_loop()
    loop.run_revolutions(1)
    first = loop.stats()
    assert loop.stats() is first  # nothing changed: the same stats, not computed again
    loop.tick()
    assert loop.stats().ticks == first.ticks + 1


def test_while_the_loop_thread_runs_another_thread_holds_the_gil_for_at_most_a_quarter_ms():
    loop, _, _, _ = make_loop()
    default = sys.getswitchinterval()
    loop.start()
    try:
        assert sys.getswitchinterval() <= 0.00025
    finally:
        loop.close()
    assert sys.getswitchinterval() == default


def test_overlapping_loops_keep_the_switch_interval_short_until_the_last_one_closes():
    first, second = make_loop()[0], make_loop()[0]
    default = sys.getswitchinterval()
    first.start()
    second.start()
    try:
        first.close()
        assert sys.getswitchinterval() <= 0.00025  # the second loop still runs
    finally:
        first.close()
        second.close()
    assert sys.getswitchinterval() == default


def test_the_status_reads_the_mode_while_a_command_holds_the_loop_lock():
    """A driver reconnect holds the lock for seconds; the status, served on the event loop,
    must not wait behind it."""
    loop, _, _, _ = make_loop()
    loop.start_program(ScheduleProgram(["a1"] * 5))
    with loop._lock:
        answer: list[Mode] = []
        reader = threading.Thread(target=lambda: answer.append(loop.mode))
        reader.start()
        reader.join(timeout=PATIENCE_S)  # only a reader waiting for the lock takes that long
        assert answer == [Mode.EXPLORATION]


class StuckClock(SimulatedClock):
    """A simulated clock whose wait, after `ticks`, blocks until released or raises `error`."""

    def __init__(self, advance, ticks: int, error: BaseException | None = None) -> None:
        super().__init__(0.09, advance, speed=math.inf)
        self.after = ticks
        self.error = error
        self.released = threading.Event()

    def wait_next(self) -> None:
        if self.ticks >= self.after:
            if self.error is not None:
                raise self.error
            self.released.wait()
        super().wait_next()


def stuck_loop(ticks: int, error: BaseException | None = None):
    rig = build_sim_rig(seed=5)
    clock = StuckClock(rig.advance, ticks, error)
    loop = ControlLoop(rig.servo, rig.camera, clock, ActionsSection().build())
    recording = Recording()
    loop.subscribe(recording)
    return loop, recording, clock


@pytest.mark.parametrize(
    ("error", "reason"),
    [
        (
            OverflowError("timestamp too large to convert to C _PyTime_t"),
            "OverflowError: timestamp too large to convert to C _PyTime_t",
        ),
        (MemoryError(), "MemoryError"),  # says nothing by itself: an e-stop with no reason before
    ],
)
def test_an_error_outside_the_tick_estops_with_its_reason_and_reset_starts_the_loop_again(
    error, reason
):
    """As a period of inf did: the clock's wait raised outside the tick's `try`, and the loop
    thread died while the rig's status said the run went on."""
    loop, recording, clock = stuck_loop(12, error)
    program = ScheduleProgram(["a1"] * 50)
    loop.start_program(program)
    loop.start()
    try:
        wait_until(lambda: loop.mode, lambda mode: mode is Mode.ESTOP, "the e-stop")
        assert loop.estop_reason == f"loop thread ended: {reason}"
        assert loop.faults[-1] == loop.estop_reason
        assert [(e.program, e.status) for e in recording.endings] == [
            (program, ProgramStatus.FAILED)
        ]
        with pytest.raises(LoopConflict, match="e-stop"):
            loop.start_program(ScheduleProgram(["a1"]))
        clock.error = None
        clock.released.set()
        loop.reset()
        ticks = loop.ticks
        wait_until(lambda: loop.ticks, lambda now: now > ticks + 8, "ticks after the reset")
        assert loop.mode is Mode.IDLE
    finally:
        loop.close()


def test_a_loop_that_stops_ticking_is_a_fault_the_watchdog_reports():
    loop, recording, clock = stuck_loop(12)
    program = ScheduleProgram(["a1"] * 50)
    loop.start_program(program)
    loop.start()
    try:
        wait_until(lambda: loop.mode, lambda mode: mode is Mode.ESTOP, "the watchdog's e-stop")
        assert loop.estop_reason.startswith("loop stalled: no tick for ")
        assert [(e.program, e.status) for e in recording.endings] == [
            (program, ProgramStatus.FAILED)
        ]
        with pytest.raises(LoopConflict, match="e-stop"):
            loop.start_program(ScheduleProgram(["a1"]))
    finally:
        clock.released.set()
        loop.close()


def test_a_reset_that_holds_the_loop_up_reconnecting_is_no_stall():
    """A camera can take seconds to open: the loop waits on the lock meanwhile."""
    loop, _, _, _ = make_loop()
    loop.fault("camera fault: test")
    loop.start()
    try:
        ticks = loop.ticks
        wait_until(lambda: loop.ticks, lambda now: now > ticks, "a tick")
        with loop._lock:
            stalled_at = loop.ticks
            wait_until(
                lambda: time.monotonic() - loop._ticked_at,
                lambda silent_s: silent_s > loop.stall_after_s,
                "a silence past the watchdog's limit",
            )
            loop._estop_reason = None  # as reset does, before its lock is released
            loop._ticked_at = time.monotonic()
        wait_until(lambda: loop.ticks, lambda now: now > stalled_at + 8, "ticks after it")
        assert loop.mode is Mode.IDLE and not any("stalled" in f for f in loop.faults)
    finally:
        loop.close()


class FlakyServo(LoggingServo):
    """A logging servo bus whose port can be pulled: writes and releases fail until reconnect."""

    def __init__(self) -> None:
        super().__init__()
        self.plugged = True

    def _send(self, targets) -> None:
        if not self.plugged:
            raise DriverFault("port closed")
        super()._send(targets)

    def release(self) -> None:
        if not self.plugged:
            raise DriverFault("port closed")
        super().release()

    def reconnect(self) -> None:
        if not self.plugged:
            raise DriverFault("cannot open port")


class WedgedServo(LoggingServo):
    """A logging servo bus whose write, once `wedge` is set, blocks until `unwedge` is (a
    USB-serial adapter that stopped draining its buffer)."""

    def __init__(self) -> None:
        super().__init__()
        self.wedge, self.unwedge, self.wedged = (
            threading.Event(),
            threading.Event(),
            threading.Event(),
        )

    def _send(self, targets) -> None:
        if self.wedge.is_set():
            self.wedged.set()
            self.unwedge.wait()
        super()._send(targets)


def wedged_loop(release: bool) -> tuple[ControlLoop, WedgedServo]:
    rig = build_sim_rig(seed=5)
    servo = WedgedServo()
    clock = SimulatedClock(0.09, rig.advance, speed=math.inf)
    loop = ControlLoop(servo, rig.camera, clock, ActionsSection().build(), release_on_estop=release)
    loop.start_program(ScheduleProgram(["a1"] * 1000))
    return loop, servo


def estop_apart(loop: ControlLoop) -> threading.Event:
    """Press the e-stop on a thread of its own; the event is set once it has returned."""
    returned = threading.Event()
    threading.Thread(target=lambda: (loop.estop(), returned.set()), daemon=True).start()
    return returned


def test_a_servo_write_that_hangs_holds_up_neither_the_watchdog_nor_the_operators_estop(
    monkeypatch,
):
    monkeypatch.setattr("app.control.loop.WATCHDOG_FLOOR_S", 0.5)
    monkeypatch.setattr("app.control.loop.COMMAND_WAIT_S", 0.5)
    loop, servo = wedged_loop(release=True)
    loop.start()
    try:
        wait_until(lambda: len(servo.log), lambda n: n > 8, "a revolution's targets")
        servo.wedge.set()
        wait_until(lambda: loop.mode, lambda mode: mode is Mode.ESTOP, "the watchdog's e-stop")
        assert loop.estop_reason.startswith("loop stalled: no tick for ")
        assert estop_apart(loop).wait(PATIENCE_S), "the operator's e-stop did not return"
        assert "a servo write has not returned within 0.5 s" in loop.faults
        with pytest.raises(DriverFault, match="a servo write has not returned"):
            loop.reset()

        servo.wedge.clear()
        servo.unwedge.set()  # the write returns: the release it held up is sent at the reset
        wait_until(lambda: loop.ticks, lambda n: n > 0 and loop._command_lock.acquire(False))
        loop._command_lock.release()
        sent = len(servo.log)
        loop.reset()
        assert servo.log[sent:] == ["release"]
    finally:
        servo.unwedge.set()
        loop.close()


@pytest.mark.parametrize("release", [False, True])
def test_an_estop_returns_once_the_target_being_sent_is_out_and_none_follows_it(
    monkeypatch, release
):
    monkeypatch.setattr("app.control.loop.COMMAND_WAIT_S", PATIENCE_S)
    loop, servo = wedged_loop(release)
    for _ in range(8):
        loop.tick()
        loop.clock.wait_next()
    servo.wedge.set()
    ticking = threading.Thread(target=loop.tick)
    ticking.start()
    assert servo.wedged.wait(PATIENCE_S)
    returned = estop_apart(loop)
    wait_until(lambda: loop.mode, lambda mode: mode is Mode.ESTOP, "the e-stop's state")
    assert not returned.is_set()  # it waits for the write in flight
    servo.unwedge.set()
    assert returned.wait(PATIENCE_S)
    ticking.join()
    sent = len(servo.log)
    for _ in range(16):
        loop.tick()
        loop.clock.wait_next()
    assert servo.log[8:] == [servo.log[8]] + (["release"] if release else [])
    assert len(servo.log) == sent and servo.log[8] != "release"


def test_a_release_the_fault_kept_from_the_port_is_sent_once_the_port_is_back():
    rig = build_sim_rig(seed=5)
    servo = FlakyServo()
    camera = UnpluggableCamera(rig.camera)
    clock = SimulatedClock(0.09, rig.advance, speed=math.inf)
    loop = ControlLoop(servo, camera, clock, ActionsSection().build(), release_on_estop=True)
    loop.start_program(ScheduleProgram(["a1"] * 10))
    loop.run_revolutions(1)
    servo.plugged = False
    loop.tick()
    assert loop.mode is Mode.ESTOP and "servo fault" in loop.estop_reason
    assert "servo release failed: port closed" in loop.faults and "release" not in servo.log

    servo.plugged, camera.plugged = True, False  # the servo port is back, the camera is not
    with pytest.raises(DriverFault, match="camera not found"):
        loop.reset()
    assert servo.log[-1] == "release" and loop.mode is Mode.ESTOP


@pytest.mark.parametrize(
    ("stop", "status"),
    [
        (lambda loop: loop.estop("pressed in the lab"), ProgramStatus.ABORTED),
        (lambda loop: loop.estop(), ProgramStatus.ABORTED),
        (lambda loop: loop.fault("emergency stop"), ProgramStatus.FAILED),
    ],
)
def test_the_end_state_is_the_callers_not_read_from_the_reasons_words(stop, status):
    """An operator's e-stop aborts the run whatever its reason says; a fault fails it."""
    loop, recording, _, _ = make_loop()
    program = ScheduleProgram(["a1"] * 10)
    loop.start_program(program)
    loop.run_revolutions(1)
    stop(loop)
    assert [(e.program, e.status) for e in recording.endings] == [(program, status)]
