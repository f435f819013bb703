"""An import whose transaction does not commit leaves none of the videos it copied, so that the
same dataset imports when tried again."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from sqlalchemy import func, select, text
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import sessionmaker

from app.storage.datasets import export_dataset, import_dataset
from app.storage.db import make_engine, make_session_factory
from app.storage.migrate import upgrade
from app.storage.models import Run, VideoRow, utc_now
from app.storage.video import VideoWriter

PERIOD_S = 0.09


def database(path: Path) -> sessionmaker:
    url = f"sqlite:///{path}"
    upgrade(url)
    return make_session_factory(make_engine(url))


@pytest.fixture
def dataset(tmp_path: Path) -> Path:
    """A dataset of one ended run with its video."""
    factory, videos = database(tmp_path / "source.db"), tmp_path / "source-videos"
    writer = VideoWriter(videos / "sim" / "run-1.mp4", PERIOD_S)
    for pts in range(8):
        writer.write(np.full((120, 160, 3), 40 + pts, np.uint8), pts)
    written = writer.close()
    with factory.begin() as session:
        run = Run(kind="exploration", status="completed", params={}, ended_at=utc_now())
        session.add(run)
        session.flush()
        session.add(
            VideoRow(
                run_id=run.id,
                path="sim/run-1.mp4",
                status="complete",
                codec="h264",
                frame_period_s=PERIOD_S,
                frames=written.frames,
                width_px=written.width_px,
                height_px=written.height_px,
                bytes=written.bytes,
            )
        )
    with factory() as session:
        export_dataset(session, [run.id], tmp_path / "dataset", videos)
    return tmp_path / "dataset"


def imported_videos(videos: Path) -> list[Path]:
    return sorted(videos.rglob("*.mp4"))


def runs(factory: sessionmaker) -> int:
    with factory() as session:
        return session.scalar(select(func.count()).select_from(Run))


def test_a_commit_the_database_refuses_leaves_no_video_and_the_retry_imports(
    dataset: Path, tmp_path: Path
) -> None:
    factory, videos = database(tmp_path / "lab.db"), tmp_path / "videos"
    with factory.begin() as session:  # the last insert of the import fails at the commit
        session.execute(
            text(
                "CREATE TRIGGER full BEFORE INSERT ON imported_datasets "
                "BEGIN SELECT RAISE(ABORT, 'database or disk is full'); END"
            )
        )
    with pytest.raises(IntegrityError, match="disk is full"), factory.begin() as session:
        import_dataset(session, dataset, videos)
        assert len(imported_videos(videos)) == 1  # copied before the commit
    assert imported_videos(videos) == [] and runs(factory) == 0
    with factory.begin() as session:
        session.execute(text("DROP TRIGGER full"))
    with factory.begin() as session:
        import_dataset(session, dataset, videos)
    assert len(imported_videos(videos)) == 1 and runs(factory) == 1


def test_ctrl_c_after_the_copy_leaves_no_video_and_the_retry_imports(
    dataset: Path, tmp_path: Path
) -> None:
    factory, videos = database(tmp_path / "lab.db"), tmp_path / "videos"
    with pytest.raises(KeyboardInterrupt), factory.begin() as session:
        import_dataset(session, dataset, videos)
        raise KeyboardInterrupt
    assert imported_videos(videos) == [] and runs(factory) == 0
    with factory.begin() as session:
        import_dataset(session, dataset, videos)
    (video,) = imported_videos(videos)
    assert video.read_bytes() == next(dataset.glob("*.mp4")).read_bytes()
    assert runs(factory) == 1
