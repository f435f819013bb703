"""Offline re-vision on the simulated rig, driven tick by tick so that two rigs of one seed see
the same images: seeing a run's video again with its own thresholds reproduces it within the
codec's loss, and a run recorded with bad thresholds, seen again with good ones, gives the
transitions of the run recorded with the good ones.

The codec's loss, as bounded here: every frame's `ok` and every revolution's action and
validity identical; every frame's H within 0.5 px, but for a frame where the ball or the patch
shows as two blobs of about one size (tests/video_frames.py), whose H is the codec's coin toss;
every revolution's H̄ within 0.5 px, but for one holding such a frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from sqlalchemy import select
from sqlalchemy.orm import sessionmaker

from app.config import Settings
from app.service import runs
from app.service.revision import revise_run
from app.service.rig_choice import rig_config
from app.service.rig_service import RigService
from app.storage.db import make_engine, make_session_factory
from app.storage.migrate import upgrade
from app.storage.models import FrameRow, Run, TransitionBlock, TransitionRow, VideoRow
from app.storage.video import read_video
from app.vision.thresholds import VisionThresholds
from tests.video_frames import H_LOSS_PX, is_tie
from tests.waiting import wait_until

pytestmark = pytest.mark.video  # the test's servers keep their videos

PLAN = "a1*12,a0*8,a1*4,a0*6"
GOOD = VisionThresholds()
BAD = {"min_blob_px": 60}  # bigger than the patch: it is never found


@dataclass
class Recorded:
    factory: sessionmaker
    run_id: int
    video_dir: Path

    def frames(self, run_id: int | None = None) -> list[FrameRow]:
        with self.factory() as session:
            statement = select(FrameRow).where(FrameRow.run_id == (run_id or self.run_id))
            return session.scalars(statement.order_by(FrameRow.index)).all()

    def transitions(self, run_id: int | None = None) -> list[TransitionRow]:
        with self.factory() as session:
            statement = select(TransitionRow).where(TransitionRow.run_id == (run_id or self.run_id))
            return session.scalars(statement.order_by(TransitionRow.index)).all()

    def images(self) -> dict[int, np.ndarray]:
        with self.factory() as session:
            video = session.get(VideoRow, self.run_id)
            return dict(read_video(self.video_dir / video.path, video.frame_period_s))

    def revise(self, change: dict[str, int]) -> int:
        with self.factory() as session:
            return revise_run(session, self.run_id, change, self.video_dir).id


def record(tmp_path: Path, thresholds: VisionThresholds, seed: int = 4) -> Recorded:
    """An exploration of PLAN on a fresh simulated rig, its loop ticked on this thread: one
    revolution of rest (the first transition's start, and the video's lead-in), then the plan,
    no settle holds (they would last as long as the thresholds let the rig see the ball)."""
    tmp_path.mkdir()
    settings = Settings(
        db_url=f"sqlite:///{tmp_path / 'gyre.db'}",
        video_dir=tmp_path / "videos",
        sim_speed=math.inf,
        seed=seed,
        fit_warm_up=False,
        video_max_backlog_mb=1024.0,  # the test's whole run fits: nothing dropped
        # Niced, as tests/conftest.py has video tests' encoders (its env is not yet set for a
        # module's fixture): on cores kept busy an idle one gets no time.
        video_encoder="nice",
    )
    upgrade(settings.db_url)
    factory = make_session_factory(make_engine(settings.db_url))
    config = rig_config(settings).replace("settle", max_revolutions=0)
    service = RigService(settings, config, factory, publish=lambda message: None)
    service.loop.thresholds = thresholds
    service.recorder.start()
    service.video.start()
    service.loop.run_revolutions(1)
    with factory() as session:
        run = runs.start_exploration(session, service, {"schedule": "plan", "plan": PLAN})
    service.loop.run_until_idle()
    video = wait_until(lambda: video_of(factory, run.id), lambda v: v.status != "recording")
    service.close()  # after the video's end: on a loaded machine the stop's bound could cut it
    assert video.status == "complete", video.reason
    return Recorded(factory, run.id, settings.video_dir)


def video_of(factory: sessionmaker, run_id: int) -> VideoRow:
    with factory() as session:
        return session.get(VideoRow, run_id)


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> Recorded:
    return record(tmp_path_factory.mktemp("good") / "rig", GOOD)


@pytest.fixture(scope="module")
def bad(tmp_path_factory) -> Recorded:
    return record(tmp_path_factory.mktemp("bad") / "rig", GOOD.model_copy(update=BAD))


def assert_within_the_codecs_loss(
    seen: list[FrameRow],
    seen_transitions: list[TransitionRow],
    truth: list[FrameRow],
    truth_transitions: list[TransitionRow],
    images: dict[int, np.ndarray],
) -> None:
    assert [f.index for f in seen] == [f.index for f in truth]
    assert [(f.t, f.target_1, f.target_2) for f in seen] == [
        (f.t, f.target_1, f.target_2) for f in truth
    ]
    assert [f.ok for f in seen] == [f.ok for f in truth]
    tied_revolutions = set()
    for a, b in zip(seen, truth, strict=True):
        if is_tie(images[a.video_pts], GOOD):
            tied_revolutions.add(a.revolution)
        elif a.ok:
            assert abs(a.h - b.h) <= H_LOSS_PX, (a.index, a.h, b.h)
    assert len(tied_revolutions) <= 2
    assert [(t.action, t.cost, t.valid) for t in seen_transitions] == [
        (t.action, t.cost, t.valid) for t in truth_transitions
    ]
    for a, b in zip(seen_transitions, truth_transitions, strict=True):
        for start in (False, True):
            h_a, h_b = (a.start_h_bar, b.start_h_bar) if start else (a.h_bar, b.h_bar)
            assert (h_a is None) == (h_b is None)
            tied = (a.index - start) in tied_revolutions
            if h_a is not None and not tied:
                assert abs(h_a - h_b) <= H_LOSS_PX, (a.index, start, h_a, h_b)


def test_seeing_a_run_again_with_its_own_thresholds_reproduces_it(good: Recorded) -> None:
    derived = good.revise({})
    assert_within_the_codecs_loss(
        good.frames(derived),
        good.transitions(derived),
        good.frames(),
        good.transitions(),
        good.images(),
    )
    with good.factory() as session:
        run, source = session.get(Run, derived), session.get(Run, good.run_id)
        assert run.provenance["revision"]["source_run_id"] == good.run_id
        assert run.provenance["revision"]["frames_not_in_video"] == 0
        assert run.provenance["thresholds"] == GOOD.model_dump()
        assert (run.kind, run.status, run.revolutions_done) == ("exploration", "completed", 30)
        assert run.params == source.params and run.video.path == source.video.path
        sealed = session.execute(
            select(TransitionBlock.first_index, TransitionBlock.count).where(
                TransitionBlock.run_id == derived
            )
        ).all()
    assert [tuple(block) for block in sealed] == [(0, 30)]  # a fit reads it as columns too


def test_bad_thresholds_seen_again_with_good_ones_give_the_good_runs_transitions(
    good: Recorded, bad: Recorded
) -> None:
    recorded_bad = bad.transitions()
    assert sum(t.valid for t in recorded_bad) == 0  # the patch was never seen
    assert [(f.t, f.target_1) for f in bad.frames()] == [(f.t, f.target_1) for f in good.frames()]
    derived = bad.revise(GOOD.model_dump())
    assert_within_the_codecs_loss(
        bad.frames(derived),
        bad.transitions(derived),
        good.frames(),
        good.transitions(),
        bad.images(),
    )
    assert sum(t.valid for t in bad.transitions(derived)) == 30
    with bad.factory() as session:
        revision = session.get(Run, derived).provenance["revision"]
    assert revision["source_thresholds"]["min_blob_px"] == 60
    assert revision["thresholds"] == GOOD.model_dump()
