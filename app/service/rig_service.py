"""The rig as the service runs it: its control loop, the recorder, and the bookkeeping of runs."""

from __future__ import annotations

import secrets
import threading
from dataclasses import asdict, replace
from typing import Any

from sqlalchemy.orm import Session, sessionmaker

from app.config import Settings
from app.control.events import FrameEvent, LoopEvent, ProgramEnded, RevolutionEvent
from app.control.loop import LoopConflict
from app.control.programs import Mode, Program, SettleFirst
from app.rig.config import RigConfig, open_rig
from app.rig.simulate import rig_loop
from app.service.live_messages import Publish, frame_message, revolution_message, run_message
from app.service.live_run import LiveRun, StateOf
from app.service.rig_choice import rig_name
from app.service.rig_status import RigStatus
from app.service.run_state import RunState
from app.storage.models import Run, VideoRow, utc_now
from app.storage.provenance import code_version
from app.storage.recorder import Recorder, RecorderLimits, RevolutionRecord, RunEnded
from app.storage.rig_settings import store_thresholds
from app.storage.spill import Spill, spill_path
from app.storage.video_files import BEING_WRITTEN
from app.storage.video_layout import CODEC_LABEL, SUFFIX
from app.storage.video_recorder import VideoRecorder
from app.vision.thresholds import VisionThresholds
from hardware.interfaces import DriverFault, Frame


class RigService:
    """Owns the loop thread and the recorder; maps the loop's programs to stored runs.

    The loop's listener only updates memory and puts to queues (recorder, broadcaster).
    The run bookkeeping (`_run`, `_next_run`) changes only under the loop's lock: the loop calls
    the listener holding it, and a request takes it around its loop command, so the loop's
    program, the service's runs and the order of their messages change together. `_lock` makes
    requests take turns (check, store, queue); the listener never takes it, so the locks are
    always taken in the order `_lock`, then the loop's lock.
    """

    def __init__(
        self,
        settings: Settings,
        config: RigConfig,
        session_factory: sessionmaker,
        publish: Publish,
    ):
        self.settings = settings
        self.config = config
        self.rig_name = rig_name(settings, config)
        self.rig = open_rig(config, sim_speed=settings.sim_speed)
        rig = self.rig
        self.loop = rig_loop(rig)
        limits = RecorderLimits(settings.record_max_backlog, settings.record_give_up_s)
        spill = Spill(
            spill_path(settings.db_url, self.rig_name, settings.data_dir, settings.record_spill_dir)
        )
        self.recorder = Recorder(session_factory, self._cannot_record, limits, spill=spill)
        self.video: VideoRecorder | None = None
        if settings.video:
            backlog_bytes = int(settings.video_max_backlog_mb * 2**20)
            self.video = VideoRecorder(
                settings.video_dir,
                self.recorder.put,
                backlog_bytes,
                settings.video_encoder,
                settings.video_preset,
            )
            self.loop.keep_images = True
        self._last_revolution: RevolutionEvent | None = None  # a lead-in for the next run's video
        self.active_policy_id: int | None = None
        self._publish = publish
        self._run: LiveRun | None = None
        self._next_run: LiveRun | None = None  # a control run queued to take over from _run
        self._lock = threading.Lock()
        self.loop.subscribe(self._on_event)
        if rig.startup_faults:
            self.loop.fault("driver fault at start-up: " + "; ".join(rig.startup_faults))

    def start(self) -> None:
        self.recorder.start()
        if self.video is not None:
            self.video.start()
        self.loop.start(self.settings.loop_fifo_priority)

    def close(self) -> None:
        self.loop.close()
        with self.loop.lock:
            ending = [live for live in (self._run, self._next_run) if live is not None]
            self._run = self._next_run = None
        for live in ending:
            self.recorder.put(RunEnded(live.id, "aborted", "server shut down", utc_now()))
            self._end_video(live)
        if self.video is not None:
            self.video.close()  # before the recorder: it records each video's end
        self.recorder.close()
        self.rig.close()

    def reset(self) -> None:
        """Leave e-stop; outside e-stop nothing is touched. LoopConflict while the recorder
        cannot write or the drivers are lost: no motion without recording, and no driver
        exception leaves the service."""
        if self.loop.mode is not Mode.ESTOP:
            return
        if (fault := self.recorder.fault) is not None:
            raise LoopConflict(f"{fault}; {self.recorder.backlog} records still queued")
        try:
            self.loop.reset()
        except DriverFault as fault:
            raise LoopConflict(f"the drivers are still lost: {fault}") from None

    def estop(self) -> None:
        """Hold the arm where it is (the operator's e-stop)."""
        self.loop.estop()

    def stop(self) -> None:
        """End the current run, if any; the rig holds."""
        self.loop.stop_program()

    @property
    def thresholds(self) -> VisionThresholds:
        return self.loop.thresholds

    def set_thresholds(self, session: Session, thresholds: VisionThresholds) -> None:
        """Store the rig's thresholds, then hand them to the loop: its next frame is classified
        with them, and a restart keeps them (the stored ones override the rig file's)."""
        store_thresholds(session, self.rig_name, thresholds)
        session.commit()
        self.loop.thresholds = thresholds

    @property
    def newest_frame(self) -> Frame | None:
        return self.loop.last_frame

    @property
    def frame_interval_s(self) -> float:
        """The time between two camera frames, on the wall clock (the simulator's runs faster)."""
        return self.loop.clock.wall_period_s

    def _cannot_record(self, reason: str) -> None:
        """The recorder's fault (any thread): hold at once and end the run."""
        self.loop.fault(reason)

    @property
    def run(self) -> RunState | None:
        live = self._run
        return live.run if live is not None else None

    def start_run(
        self, session: Session, run: Run, program: Program, state_of: StateOf | None = None
    ) -> RunState:
        """Store the run and queue its program; LoopConflict (nothing stored) if the rig is busy."""
        with self._lock:
            if self._run is not None or self.loop.program is not None:
                raise LoopConflict("a run is in progress; stop it first")
            if self.loop.mode is Mode.ESTOP:
                raise LoopConflict(f"the rig is in e-stop ({self.loop.estop_reason}); reset it")
            program = self._from_rest(program)
            live = self._store(session, run, program, state_of)
            try:
                with self.loop.lock:  # its end, even at once, is published after its start
                    self.loop.start_program(program)
                    self._run = live
                    self._publish(run_message(live.run))
            except LoopConflict:  # an e-stop came in meanwhile
                self._end_video(live)
                _discard(session, run)
                raise
        return live.run

    def _from_rest(self, program: Program) -> Program:
        """Explorations and evaluations begin at rest ([settle]); control starts at once."""
        if program.mode not in (Mode.EXPLORATION, Mode.EVALUATION):
            return program
        settle = self.config.settle
        return SettleFirst(
            program, settle.rest_h_bar_px, settle.revolutions, settle.max_revolutions
        )

    def switch_control(
        self, session: Session, run: Run, program: Program, state_of: StateOf | None = None
    ) -> RunState | None:
        """Hand a running control run over to a new one at the next revolution boundary.

        The rig never holds in between; the old run completes ("replaced by …"). Returns None,
        storing nothing, when no control run is on; LoopConflict if a switch is already queued.
        """
        with self._lock:
            live = self._run
            if live is None or live.run.kind != "control":
                return None
            if self._next_run is not None:
                raise LoopConflict("a policy switch is already queued; wait for it")
            following = self._store(session, run, program, state_of)
            try:
                with self.loop.lock:
                    self.loop.replace_program(program)
                    self._next_run = following
            except LoopConflict:  # the old run ended meanwhile (an e-stop, a stop)
                self._end_video(following)
                _discard(session, run)
                raise
        return following.run

    def provenance(self) -> dict[str, Any]:
        """What a run started now is produced by: the rig file as parsed, the thresholds and
        actions in force, the loop's period, the simulator's parameters and seed, the code."""
        snapshot: dict[str, Any] = {
            "gyre": code_version(),
            "rig_name": self.rig_name,
            "rig_file": self.config.model_dump(mode="json"),
            "thresholds": self.loop.thresholds.model_dump(),
            "loop_period_s": self.loop.clock.period_s,
            "actions": {name: asdict(action) for name, action in self.loop.actions.items()},
        }
        if self.rig.sim is not None:
            world = self.rig.sim.world
            snapshot["sim"] = {"seed": world.seed, "params": asdict(world.params)}
        return snapshot

    def _store(
        self, session: Session, run: Run, program: Program, state_of: StateOf | None
    ) -> LiveRun:
        run.rig = self.rig_name
        run.provenance = self.provenance()
        session.add(run)
        session.flush()
        video = self._video_row(run.id)
        if video is not None:
            session.add(video)
        session.commit()
        if video is not None and self.video is not None:
            self.video.open(run.id, video.path, video.frame_period_s)
        return LiveRun(program, RunState.of(run), state_of=state_of)

    def _video_row(self, run_id: int) -> VideoRow | None:
        """The run's video, to be written (a name no other run has, in the rig's folder)."""
        if self.video is None:
            return None
        return VideoRow(
            run_id=run_id,
            path=f"{self.rig_name}/run-{run_id}-{secrets.token_hex(4)}{SUFFIX}",
            status=BEING_WRITTEN,
            codec=CODEC_LABEL,
            frame_period_s=self.loop.clock.period_s,
        )

    def status(self) -> RigStatus:
        """What the rig is doing, without waiting on any lock (served on the event loop)."""
        live = self._run
        camera = self.rig.camera
        return RigStatus(
            mode=self.loop.mode,
            run=live.run if live else None,
            active_policy_id=self.active_policy_id,
            estop_reason=self.loop.estop_reason,
            faults=tuple(self.loop.faults),
            stats=self.loop.stats(),
            recorder_backlog=self.recorder.backlog,
            recorder_failures=self.recorder.failures,
            recorder_spill=self.recorder.spill.holding,
            video_dropped_frames=None if self.video is None else self.video.dropped_frames,
            video_backlog_frames=None if self.video is None else self.video.backlog_frames,
            last_detection=self.loop.last_detection,
            frame_age_s=camera.frame_age_s,
            dropped_frames=camera.dropped_frames,
            rig=self.settings.rig,
            rig_name=self.rig_name,
            sim_speed=self.settings.sim_speed,
        )

    # ----- the loop's listener: called holding the loop's lock (on the loop thread, or on the
    # thread of an e-stop / stop command) -----
    def _on_event(self, event: LoopEvent) -> None:
        live = self._run
        mine = live is not None and event.program is live.program
        if isinstance(event, FrameEvent):
            self._publish(frame_message(event, live.id if mine else None))
        elif isinstance(event, RevolutionEvent):
            state = None
            if mine and event.settling:
                live.settle(event, self.recorder)
                self._film_lead_in(live, event)
            elif mine:
                self.recorder.put(RevolutionRecord.of(live.id, event, self._film(live, event)))
                live.record(event)
                state = live.state(event.features)
            of_run = live.id if mine and not event.settling else None  # a hold is no transition
            self._publish(revolution_message(event, of_run, state))
            if mine:
                self._publish(run_message(live.run))
            if self.video is not None:
                self._last_revolution = event
        elif mine:
            self._run, self._next_run = self._next_run, None
            self._record_end(live, event)
            if self._run is not None:
                self._publish(run_message(self._run.run))
        elif (following := self._next_run) is not None and event.program is following.program:
            self._next_run = None  # a queued switch dropped by a stop: it never ran
            self._record_end(following, event)

    def _film_lead_in(self, live: LiveRun, event: RevolutionEvent) -> None:
        """A revolution before the run's first transition, for its video: so that the first
        transition's start can be seen again too."""
        if self.video is not None and len(event.images) == len(event.frames):
            start = live.video_lead_in
            self.video.put(live.id, [(start + k, image) for k, image in enumerate(event.images)])
            live.video_lead_in += len(event.images)

    def _film(self, live: LiveRun, event: RevolutionEvent) -> int | None:
        """Queue a transition's images for the run's video: the video's lead-in (the frames its
        rows' pts are offset by), or None when the revolution is not in the video."""
        if self.video is None or len(event.images) != len(event.frames):
            return None
        previous = self._last_revolution
        first_start = previous is not None and previous.features is event.start
        if event.index == 0 and live.video_lead_in == 0 and first_start:
            self._film_lead_in(live, previous)  # the revolution the first start comes from
        lead_in, first = live.video_lead_in, event.index * len(event.frames)
        images = [(lead_in + first + k, image) for k, image in enumerate(event.images)]
        return lead_in if self.video.put(live.id, images) else None

    def _end_video(self, live: LiveRun) -> None:
        if self.video is not None:
            self.video.end(live.id, live.video_lead_in)

    def _record_end(self, live: LiveRun, event: ProgramEnded) -> None:
        ended_at = utc_now()
        self.recorder.put(RunEnded(live.id, event.status.value, event.reason, ended_at))
        self._end_video(live)
        ended = replace(live.run, status=event.status.value, reason=event.reason, ended_at=ended_at)
        self._publish(run_message(ended))


def _discard(session: Session, run: Run) -> None:
    """Delete a run whose program the loop refused: it never ran (its video is left empty). The
    video row goes first, in a flush of its own: no relationship tells the unit of work that it
    refers to the run."""
    if (video := session.get(VideoRow, run.id)) is not None:
        session.delete(video)
        session.flush()
    session.delete(run)
    session.commit()
