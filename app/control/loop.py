"""The control loop: frame → detection → revolution bookkeeping → decision → servo targets."""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from app.control import switch_interval
from app.control.actions import Action, Hold
from app.control.clock import Clock
from app.control.events import FrameEvent, LoopEvent, ProgramEnded, ProgramStatus, RevolutionEvent
from app.control.programs import ACTION_NAMES, Mode, Program, SettleFirst
from app.control.realtime import request_fifo
from app.control.samples import RecentSamples
from app.vision.detect import Detection
from app.vision.features import NO_FEATURES, revolution_features
from app.vision.thresholds import VisionThresholds
from app.vision.window import WindowedDetector
from hardware.interfaces import NEUTRAL_NOTCH, Camera, DriverFault, Frame, ServoBus, Targets

log = logging.getLogger(__name__)

Listener = Callable[[LoopEvent], None]
SECTIONS = ("read", "detect", "decide", "command")
OPERATOR_ESTOP = "emergency stop"
# The watchdog's fault: no tick for this many of the clock's wall-clock periods, and never less
# than the floor (a simulator unpaced, a pause of the collector, a busy machine's scheduler),
# plus however long the camera may wait for a frame before it faults on its own.
WATCHDOG_PERIODS = 5
WATCHDOG_FLOOR_S = 2.0
# How long an e-stop or a reset waits for a servo write in flight: longer than any write a rig
# file allows (`write_timeout_s` ≤ 1 s), so only a write that hangs is not waited out.
COMMAND_WAIT_S = 2.0
# The shortest wall-clock period at which the loop's thread takes SCHED_FIFO: five times a tick of
# the simulated rig here (≈ 0.4 ms of physics, rendering and vision), so a real-time loop leaves
# its core at least four fifths idle; real time (90 ms) and --sim-speed 20 (4.5 ms) are above it.
MIN_FIFO_PERIOD_S = 0.002


class LoopConflict(RuntimeError):
    """A command that the loop's current state does not allow (a run is on, or e-stop)."""


@dataclass(frozen=True)
class LoopStats:
    """Timing and health of the loop, as shown on the rig's status."""

    ticks: int
    overruns: int
    detection_failures: int
    clamped_targets: int
    tick_p50_ms: float
    tick_p99_ms: float
    lateness_ms: float
    section_p99_ms: dict[str, float]
    scheduling: str
    servo_verified: bool  # the servo controller answered at open (a Mini SSC never does)


class ControlLoop:
    """Runs a rig one tick per camera frame; decides once per revolution.

    Commands from other threads (start, stop, e-stop, reset) only set state under a lock; a new
    program begins at the next revolution boundary, so a revolution is never split between two
    actions. Listeners are called on the loop thread and must not block (hand off to a queue).
    Servo targets are sent outside that lock, one at a time under a lock of their own: a write
    that hangs holds up no e-stop and no watchdog, and none is sent once the rig is in e-stop.

    On its thread (`start`) the loop cannot die silently: whatever escapes a tick or the clock
    puts it into e-stop with the reason, and a watchdog puts a loop that stopped ticking there.
    """

    def __init__(
        self,
        servo: ServoBus,
        camera: Camera,
        clock: Clock,
        actions: Mapping[str, Action],
        thresholds: VisionThresholds | None = None,
        home_targets: Targets = (NEUTRAL_NOTCH, NEUTRAL_NOTCH),
        release_on_estop: bool = False,
    ) -> None:
        self.servo = servo
        self.camera = camera
        self.clock = clock
        self.actions = dict(actions)
        self.thresholds = thresholds or VisionThresholds()
        self.detector = WindowedDetector()
        self.release_on_estop = release_on_estop
        self.keep_images = False  # hand each revolution's camera images to the listeners
        self.hold = Hold(frames=next(iter(self.actions.values())).frames)
        self._listeners: list[Listener] = []
        self._lock = threading.RLock()
        self._command_lock = threading.Lock()  # held while a target is sent (`_command`)
        self._thread: threading.Thread | None = None
        self._watchdog: threading.Thread | None = None
        self._stop_thread = threading.Event()
        self._fifo_priority = 0
        self._ticked_at = time.monotonic()  # the loop thread's last sign of life
        self._stalled = False  # the watchdog has reported the current silence
        self._holds_switch_interval = False
        self._release_owed = False  # an e-stop's release that could not reach the servos
        self._program: Program | None = None
        self._pending: Program | None = None
        self._stop_requested = False
        self._estop_reason: str | None = None
        self._drivers_opened = 0
        self.faults: deque[str] = deque(maxlen=20)
        self.last_frame: Frame | None = None
        self.last_detection: Detection | None = None
        self.last_revolution: RevolutionEvent | None = None
        self._targets = home_targets
        self._schedule: list[Targets] = []
        self._action: Action = self.hold
        self._frames: list[FrameEvent] = []
        self._images: list[np.ndarray] = []
        self._revolution_open = False  # frames after a revolution's commands belong to it
        self._settling = False  # this revolution's hold only brings the ball to rest
        self._revolution = 0
        self._program_revolutions = 0
        self._previous = NO_FEATURES
        self._tick_ms = RecentSamples()
        self._section_ms = {name: RecentSamples() for name in SECTIONS}
        self.detection_failures = 0
        self.ticks = 0
        self._stats: tuple[tuple, LoopStats] | None = None  # stats() of the state in the key
        self.faults.extend(servo.controller_errors())  # latched when the servo bus was opened
        self.scheduling = "normal"  # the loop thread's, as request_fifo words it

    # ----- commands (any thread) -----
    def subscribe(self, listener: Listener) -> None:
        self._listeners.append(listener)

    @property
    def mode(self) -> Mode:
        """Read without the lock, so that a status served on the event loop never waits behind a
        tick or a driver reconnect: each read is atomic, at worst a moment old, and every command
        checks the state again under the lock."""
        if self._estop_reason is not None:
            return Mode.ESTOP
        program = self._program or self._pending
        return program.mode if program is not None else Mode.IDLE

    @property
    def lock(self) -> threading.RLock:
        """Held while the loop changes its program and while it calls its listeners: an owner of
        a listener takes it to change what that listener reads together with a command."""
        return self._lock

    @property
    def program(self) -> Program | None:
        with self._lock:
            return self._program or self._pending

    @property
    def estop_reason(self) -> str | None:
        return self._estop_reason

    def start_program(self, program: Program) -> None:
        """Queue a program to begin at the next revolution boundary."""
        with self._lock:
            if self._estop_reason is not None:
                raise LoopConflict(f"the rig is in e-stop ({self._estop_reason}); reset it first")
            if self._program is not None or self._pending is not None:
                raise LoopConflict("a run is in progress; stop it first")
            self._pending = program
            self._stop_requested = False

    def replace_program(self, program: Program) -> None:
        """Queue `program` to take over from the running one at the next revolution boundary.

        The running program ends there (completed, "replaced by …") and the new one decides that
        same revolution, so the arm never holds in between: a control policy switched live.
        """
        with self._lock:
            if self._estop_reason is not None:
                raise LoopConflict(f"the rig is in e-stop ({self._estop_reason}); reset it first")
            if self._program is None or self._stop_requested:
                raise LoopConflict("no running program to replace")
            if self._pending is not None:
                raise LoopConflict("a replacement is already queued")
            self._pending = program

    def stop_program(self) -> None:
        """End the current program at the next revolution boundary (status aborted)."""
        with self._lock:
            if self._pending is not None:
                pending, self._pending = self._pending, None
                self._emit(ProgramEnded(pending, ProgramStatus.ABORTED, 0, "stopped"))
            self._stop_requested = self._program is not None

    def estop(self, reason: str = OPERATOR_ESTOP) -> None:
        """The operator's stop: hold at once (or release the servos, if so configured), end any
        program (aborted), and refuse motion until `reset`."""
        self._halt(reason, ProgramStatus.ABORTED)

    def fault(self, reason: str) -> None:
        """A fault stops the rig as an e-stop does; the program ends failed, for that reason."""
        self._halt(reason, ProgramStatus.FAILED)

    def _halt(self, reason: str, ended: ProgramStatus) -> None:
        """E-stop, then wait out the target being sent, if one is, so that none follows the
        e-stop's return (or its release); a write that hangs is not waited for past
        COMMAND_WAIT_S, and a release it holds up is owed."""
        with self._lock:
            if self._estop_reason is not None:
                return
            self._estop_reason = reason
            self.faults.append(reason)
            self._end_program(ended, reason)
            self._frames = []
            self._images = []
            self._schedule = []
            self._revolution_open = False
        if not self._command_lock.acquire(timeout=COMMAND_WAIT_S):
            self.faults.append(f"a servo write has not returned within {COMMAND_WAIT_S:g} s")
            self._release_owed = self.release_on_estop
            return
        try:
            if self.release_on_estop:
                self._release()
        finally:
            self._command_lock.release()

    def _release(self) -> None:
        """Servos limp (no pulses) until `reset`: no tick writes a target while in e-stop. A
        release that fails is owed, and sent once the port is back. Called holding
        `_command_lock`."""
        try:
            self.servo.release()
        except DriverFault as fault:
            self.faults.append(f"servo release failed: {fault}")
            self._release_owed = True
        else:
            self._release_owed = False

    def reset(self) -> None:
        """Leave e-stop after re-opening the drivers; raises DriverFault if they are still lost.
        The servo controller's latched errors, if it keeps any, join the faults on the status.

        A releasing rig releases again as soon as its servo port is back: the release at the
        e-stop could not reach a port that the fault had closed. A loop thread that ended is
        started again."""
        with self._lock:
            if not self._command_lock.acquire(timeout=COMMAND_WAIT_S):
                raise DriverFault(f"a servo write has not returned within {COMMAND_WAIT_S:g} s")
            try:
                self.servo.reconnect()
                self.faults.extend(self.servo.controller_errors())  # what led to the fault
                if self._release_owed:
                    self._release()
            finally:
                self._command_lock.release()
            self.camera.reconnect()
            self._drivers_opened += 1  # a read that raced with the reconnect is not a fault
            self._estop_reason = None
            self.clock.reset()
            self._ticked_at = time.monotonic()  # the reconnect held the loop up, not a stall
            thread = self._thread
            if thread is not None and not thread.is_alive() and not self._stop_thread.is_set():
                self._thread = self._start_thread()

    # ----- running -----
    def start(self, fifo_priority: int = 0) -> None:
        """Run ticks on a background thread until `close`, on SCHED_FIFO at `fifo_priority`
        (0: the normal scheduler) if the clock keeps real time (app.control.realtime), and its
        watchdog beside it.

        Meanwhile the interpreter's switch interval is short (app.control.switch_interval). A
        clock whose ticks come less than MIN_FIFO_PERIOD_S apart (a simulator run as fast as it
        goes, or nearly) is not made real-time: with no sleep between its ticks it would hold a
        core at that priority. A simulator sped up within that bound is, so that what else the
        server runs (its video encoder, a fit) waits for it as at real time.
        """
        switch_interval.hold()
        self._holds_switch_interval = True
        self._stop_thread.clear()
        self._fifo_priority = fifo_priority if self.clock.wall_period_s >= MIN_FIFO_PERIOD_S else 0
        self._thread = self._start_thread()
        self._watchdog = threading.Thread(
            target=self._watch, name="control-loop-watchdog", daemon=True
        )
        self._watchdog.start()

    def _start_thread(self) -> threading.Thread:
        self._ticked_at = time.monotonic()
        thread = threading.Thread(
            target=self._run_forever, args=(self._fifo_priority,), name="control-loop", daemon=True
        )
        thread.start()
        return thread

    def close(self) -> None:
        self._stop_thread.set()
        for thread in (self._thread, self._watchdog):
            if thread is not None:
                thread.join(timeout=5.0)
        self._thread = self._watchdog = None
        if self._holds_switch_interval:
            self._holds_switch_interval = False
            switch_interval.release()

    def run_until_idle(self) -> None:
        """Tick on the caller's thread until no program is running or pending (CLI, tests)."""
        while self.program is not None:
            self.tick()
            self.clock.wait_next()

    def run_revolutions(self, revolutions: int) -> None:
        """Tick on the caller's thread for a number of revolutions (e.g. idle settling)."""
        target = self._revolution + revolutions
        while self._revolution < target:
            self.tick()
            self.clock.wait_next()

    def _run_forever(self, fifo_priority: int) -> None:
        """Tick until `close`. A tick's error e-stops and the loop goes on; anything else that
        escapes (the clock's wait) ends the thread, in e-stop with the reason on the status."""
        try:
            self.scheduling = request_fifo(fifo_priority) if fifo_priority else "normal"
            while not self._stop_thread.is_set():
                try:
                    self.tick()
                except Exception as error:  # the loop must outlive any bug in one tick
                    log.exception("control loop tick failed")
                    self.fault(f"loop error: {describe(error)}")
                self.clock.wait_next()
                self._ticked_at = time.monotonic()
        except Exception as error:
            log.exception("control loop thread ended")
            self.fault(f"loop thread ended: {describe(error)}")

    @property
    def stall_after_s(self) -> float:
        """How long without a tick the watchdog takes for a stalled loop (WATCHDOG_PERIODS)."""
        periods_s = WATCHDOG_PERIODS * self.clock.wall_period_s
        return max(periods_s, WATCHDOG_FLOOR_S) + self.camera.read_timeout_s

    def _watch(self) -> None:
        """Report a loop thread that stopped ticking (stuck, or ended) as a fault: the rig
        e-stops and its run fails, so that no status shows a run going on a dead loop."""
        limit_s = self.stall_after_s
        while not self._stop_thread.wait(limit_s / 4):
            if time.monotonic() - self._ticked_at <= limit_s:
                self._stalled = False
                continue
            with self._lock:  # a reset holding it re-opens drivers: it is no stall
                silent_s = time.monotonic() - self._ticked_at
                if silent_s <= limit_s or self._stalled:
                    continue
                self._stalled = True
                thread = self._thread
                ended = thread is None or not thread.is_alive()
                reason = (
                    "loop thread ended" if ended else f"loop stalled: no tick for {silent_s:.1f} s"
                )
                if self._estop_reason is None:
                    self.fault(reason)
                else:
                    self.faults.append(reason)

    def tick(self) -> None:
        """One frame: read, detect, account the revolution, decide, command.

        The camera is read, the frame classified and the targets sent outside the lock: a driver
        may block up to its timeout (or, failing, longer), and status requests, e-stops and the
        watchdog must not wait behind it.
        """
        started = time.perf_counter()
        frame: Frame | None = None
        detection: Detection | None = None
        fault: DriverFault | None = None
        targets: Targets | None = None
        drivers_opened = self._drivers_opened
        try:
            frame = self.camera.read_latest()
        except DriverFault as error:
            fault = error
        read_done = self._timed("read", started)
        if frame is not None:
            detection = self.detector.detect(frame.image, self.thresholds)
            self.last_frame, self.last_detection = frame, detection
            self._timed("detect", read_done)
        with self._lock:
            if self._estop_reason is None:
                if fault is not None and drivers_opened == self._drivers_opened:
                    self.fault(f"camera fault: {fault}")
                elif frame is not None and detection is not None:
                    targets = self._tick_running(frame, detection)
        if targets is not None:
            self._command(targets)
        self.ticks += 1
        self._tick_ms.append(1000.0 * (time.perf_counter() - started))

    def _timed(self, section: str, since: float) -> float:
        now = time.perf_counter()
        self._section_ms[section].append(1000.0 * (now - since))
        return now

    def _tick_running(self, frame: Frame, detection: Detection) -> Targets | None:
        """Account the frame to its revolution; at a boundary decide; the next target to send."""
        t = time.perf_counter()
        if not detection.ok:
            self.detection_failures += 1
        if self._revolution_open:
            self._frames.append(self._frame_event(frame, detection))
            if self.keep_images:
                self._images.append(frame.image)
        if not self._schedule:
            if self._revolution_open:
                self._finish_revolution()
            self._begin_revolution()
        self._timed("decide", t)
        if self._estop_reason is not None:  # a listener e-stopped (cannot record): no command
            return None
        return self._schedule.pop(0)

    def _command(self, targets: Targets) -> None:
        """Send a tick's targets, unless the rig went into e-stop since they were chosen."""
        started = time.perf_counter()
        try:
            with self._command_lock:
                if self._estop_reason is not None:
                    return
                self._targets = self.servo.write(targets)
        except DriverFault as fault:  # the lock is let go by now: the e-stop takes it
            self.fault(f"servo fault: {fault}")
            return
        self._timed("command", started)

    def _frame_event(self, frame: Frame, detection: Detection) -> FrameEvent:
        event = FrameEvent(
            tick=self.ticks,
            t_s=frame.t_s,
            detection=detection,
            targets=self._targets,
            action=self._action.name,
            mode=self.mode,
            program=self._program,
            revolution=self._revolution,
            frame_in_revolution=len(self._frames),
        )
        self._emit(event)
        return event

    def _finish_revolution(self) -> None:
        action = ACTION_NAMES.index(self._action.name)
        features = revolution_features([f.detection for f in self._frames], action)
        event = RevolutionEvent(
            program=self._program,
            index=self._program_revolutions if self._program is not None else self._revolution,
            action=self._action.name,
            cost=self._action.cost,
            start=self._previous,
            features=features,
            frames=tuple(self._frames),
            settling=self._settling,
            images=tuple(self._images),
        )
        self._frames = []
        self._images = []
        self._previous = features
        self._revolution += 1
        self.last_revolution = event
        if self._program is not None and not self._settling:
            self._program_revolutions += 1
        self._emit(event)

    def _begin_revolution(self) -> None:
        """Pick the next revolution's action: the program's, or hold."""
        if self._program is not None and self._stop_requested:
            self._end_program(ProgramStatus.ABORTED, "stopped")
        if self._program is not None and self._pending is not None:
            self._end_running(ProgramStatus.COMPLETED, f"replaced by {self._pending.label}")
        if self._program is None and self._pending is not None:
            self._program, self._pending = self._pending, None
            self._program_revolutions = 0
        name, self._settling = None, False
        if self._program is not None:
            name = self._program.next_action(self._previous)
            self._settling = isinstance(self._program, SettleFirst) and self._program.settling
            if name is None:
                self._end_program(ProgramStatus.COMPLETED)
        self._action = self.actions[name] if name is not None else self.hold
        self._schedule = self._action.schedule(self._targets)
        self._revolution_open = True

    def _end_program(self, status: ProgramStatus, reason: str | None = None) -> None:
        """End the running program, then the queued one, which will never start."""
        self._end_running(status, reason)
        pending, self._pending = self._pending, None
        if pending is not None:
            self._emit(ProgramEnded(pending, status, 0, reason))

    def _end_running(self, status: ProgramStatus, reason: str | None = None) -> None:
        program, self._program = self._program, None
        self._stop_requested = False
        if program is not None:
            self._emit(ProgramEnded(program, status, self._program_revolutions, reason))
        self._program_revolutions = 0

    def _emit(self, event: LoopEvent) -> None:
        for listener in self._listeners:
            try:
                listener(event)
            except Exception:
                log.exception("loop listener failed")

    # ----- status -----
    def stats(self) -> LoopStats:
        """The loop's stats, computed again only once they have changed (at most once a tick):
        status is polled faster than the loop ticks, and the percentiles are the costly part."""
        key = (
            self.ticks,
            self.clock.overruns,
            self.clock.last_lateness_s,
            self.detection_failures,
            self.servo.clamped_count,
            self.scheduling,
            self.servo.verified,
        )
        if self._stats is None or self._stats[0] != key:
            self._stats = key, self._compute_stats()
        return self._stats[1]

    def _compute_stats(self) -> LoopStats:
        tick_p50, tick_p99 = self._tick_ms.percentiles(50, 99)
        sections = {name: values.percentiles(99)[0] for name, values in self._section_ms.items()}
        return LoopStats(
            ticks=self.ticks,
            overruns=self.clock.overruns,
            detection_failures=self.detection_failures,
            clamped_targets=self.servo.clamped_count,
            tick_p50_ms=tick_p50,
            tick_p99_ms=tick_p99,
            section_p99_ms=sections,
            lateness_ms=1000.0 * self.clock.last_lateness_s,
            scheduling=self.scheduling,
            servo_verified=self.servo.verified,
        )


def describe(error: BaseException) -> str:
    """An error in words, its type included: some say nothing (MemoryError())."""
    text = str(error)
    return f"{type(error).__name__}: {text}" if text else type(error).__name__
