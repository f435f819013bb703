"""`gyre export`, `import`, `prune` and `revision` on the database `--db` names: its videos where
the server keeps them for it, no database made by a mistyped URL, and bad input refused in one
line."""

from __future__ import annotations

import json
import sys
from datetime import timedelta
from pathlib import Path

import pytest
from typer.testing import CliRunner

from app.cli import cli
from app.storage.db import make_engine, make_session_factory
from app.storage.migrate import upgrade
from app.storage.models import Run, VideoRow, utc_now
from app.storage.recorder import RunEnded, SettleRecord
from app.storage.spill import Spill
from app.storage.video_recorder import VideoEnded
from tests.api.test_datasets import one_line_refusal

VIDEO_NAME = "sim/run-1.mp4"


@pytest.fixture
def lab(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A data directory whose default database is `default/gyre.db`, and no video directory
    forced: each database's videos are the server's for it (`videos` beside its file)."""
    monkeypatch.setenv("GYRE_DATA_DIR", str(tmp_path / "default"))
    monkeypatch.delenv("GYRE_DB_URL", raising=False)
    monkeypatch.delenv("GYRE_VIDEO_DIR", raising=False)
    return tmp_path


def database_with_a_video(directory: Path, content: bytes, days_ago: float = 40) -> str:
    """An SQLite database in `directory` with one ended run whose video (`content`, not
    probed by these commands) lies in `directory`/videos as a server there records it."""
    url = f"sqlite:///{directory / 'gyre.db'}"
    upgrade(url)
    with make_session_factory(make_engine(url)).begin() as session:
        ended = utc_now() - timedelta(days=days_ago)
        run = Run(
            kind="exploration",
            status="completed",
            schedule="plan",
            params={},
            started_at=ended - timedelta(hours=1),
            ended_at=ended,
            provenance={},
        )
        session.add(run)
        session.flush()
        session.add(
            VideoRow(run_id=run.id, path=VIDEO_NAME, status="complete", codec="h264", **SIZES)
        )
    video = directory / "videos" / VIDEO_NAME
    video.parent.mkdir(parents=True)
    video.write_bytes(content)
    return url


SIZES = {"frame_period_s": 0.09, "frames": 16, "width_px": 160, "height_px": 120, "bytes": 8}


def gyre(*args: str):
    return CliRunner().invoke(cli, list(args))


def test_prune_of_another_database_removes_only_that_databases_videos(lab: Path) -> None:
    database_with_a_video(lab / "default", b"default!")
    other = database_with_a_video(lab / "other", b"other!!!")
    result = gyre("prune", "--frames-older-than", "30", "--db", other)
    assert result.exit_code == 0, result.output
    assert "1 videos" in result.output
    assert not (lab / "other" / "videos" / VIDEO_NAME).exists()
    assert (lab / "default" / "videos" / VIDEO_NAME).read_bytes() == b"default!"


def test_export_of_another_database_carries_that_databases_video(lab: Path) -> None:
    database_with_a_video(lab / "default", b"default!")
    other = database_with_a_video(lab / "other", b"other!!!")
    out = lab / "dataset"
    result = gyre("export", "--runs", "1", "--out", str(out), "--db", other)
    assert result.exit_code == 0, result.output
    (entry,) = json.loads((out / "manifest.json").read_text())["files"]["videos"]
    assert (out / entry["path"]).read_bytes() == b"other!!!"


def spill_of(path: Path, record) -> Path:
    Spill(path).keep(record.to_json(), "the database rejected it")
    return path


@pytest.mark.parametrize(
    ("record", "missing"),
    [
        (RunEnded(1, "completed", None, utc_now()), "run 1"),
        (SettleRecord(1, (12.0, None)), "run 1"),
        (VideoEnded(1, "complete", 0, 8, 0, 160, 120, 4096), "its video"),
    ],
)
def test_a_spill_file_for_runs_not_in_the_database_is_refused_and_kept(
    lab: Path, record, missing: str
) -> None:
    """A run's end, its settle holds or its video's end found no row to go to: not "imported"."""
    url = f"sqlite:///{lab / 'other' / 'gyre.db'}"
    upgrade(url)  # an existing database without that run
    spill = spill_of(lab / "gyre.db-sim.spill.jsonl", record)
    kept = spill.read_bytes()
    result = gyre("import", str(spill), "--db", url)
    assert result.exit_code == 1, result.output
    assert f"record 1 ({type(record).__name__} of run 1)" in result.output
    assert f"{missing} is not in this database" in result.output
    assert spill.read_bytes() == kept and list(lab.glob("*.imported-*")) == []


@pytest.mark.parametrize(
    "command",
    [
        ["import", "SPILL"],
        ["export", "--runs", "1", "--out", "OUT"],
        ["export", "--format", "mcap", "--runs", "1", "--out", "OUT.mcap"],
        ["prune", "--frames-older-than", "1"],
        ["revision", "1"],
    ],
)
def test_a_database_not_there_is_refused_not_made(lab: Path, command: list[str]) -> None:
    spill = spill_of(lab / "gyre.db-sim.spill.jsonl", SettleRecord(1, (12.0,)))
    args = [str(spill) if a == "SPILL" else a.replace("OUT", str(lab / "out")) for a in command]
    mistyped = lab / "lab" / "gyer.db"
    result = gyre(*args, "--db", f"sqlite:///{mistyped}")
    assert one_line_refusal(result) == (
        f"gyre: no Gyre database at sqlite:///{mistyped}; give --db the URL of an existing one"
    )
    assert not mistyped.exists() and not mistyped.parent.exists()
    assert spill.exists() and not list(lab.glob("out*"))


def usage_error(result) -> str:
    """Click's refusal of an option: exit code 2, a message, no traceback."""
    assert result.exit_code == 2, (result.output, result.exception)
    assert isinstance(result.exception, SystemExit) and "Traceback" not in result.output
    return " ".join(result.output.split())


@pytest.mark.parametrize("days", ["inf", "1e6", "nan", "-1"])
def test_prune_refuses_an_age_out_of_range_and_deletes_nothing(lab: Path, days: str) -> None:
    url = database_with_a_video(lab / "other", b"other!!!")
    refusal = usage_error(gyre("prune", "--frames-older-than", days, "--db", url))
    assert "--frames-older-than" in refusal
    assert (lab / "other" / "videos" / VIDEO_NAME).exists()


@pytest.mark.parametrize("runs", ["99999999999999999999", "0", ",", ""])
@pytest.mark.parametrize("format", ["parquet", "mcap"])
def test_export_refuses_run_ids_no_database_holds(lab: Path, runs: str, format: str) -> None:
    url = database_with_a_video(lab / "other", b"other!!!")
    out = lab / "out"
    result = gyre("export", "--runs", runs, "--format", format, "--out", str(out), "--db", url)
    assert "--runs" in usage_error(result) and not out.exists()


@pytest.mark.parametrize(
    ("url", "problem"),
    [
        ("sqlite:///NOT_A_DATABASE", "cannot open the database at sqlite:///"),
        ("foo://lab/gyre", "--db foo://lab/gyre: foo:// is no database SQLAlchemy knows"),
        (
            "postgresql://gyre:s3cret@127.0.0.1/gyre",
            "--db postgresql://gyre:***@127.0.0.1/gyre: postgresql:// needs the Python module "
            "'psycopg', which is not installed; name the one Gyre uses: postgresql+psycopg2://",
        ),
    ],
)
@pytest.mark.parametrize("command", [["prune", "--frames-older-than", "1"], ["import", "DIR"]])
def test_a_database_that_cannot_be_opened_is_one_line(
    lab: Path, monkeypatch: pytest.MonkeyPatch, url: str, problem: str, command: list[str]
) -> None:
    monkeypatch.setitem(sys.modules, "psycopg", None)  # not installed, wherever this runs
    not_a_database = lab / "notes.txt"
    not_a_database.write_text("not a database\n" * 100)
    url = url.replace("NOT_A_DATABASE", str(not_a_database))
    args = [str(lab) if a == "DIR" else a for a in command]
    refusal = one_line_refusal(gyre(*args, "--db", url))
    assert refusal.startswith(f"gyre: {problem}"), refusal
    assert "s3cret" not in refusal
    assert not_a_database.read_text() == "not a database\n" * 100


def test_a_database_url_that_is_none_is_refused_naming_the_option(lab: Path) -> None:
    refusal = usage_error(gyre("prune", "--frames-older-than", "1", "--db", "nonsense"))
    assert "--db / GYRE_DB_URL: not an SQLAlchemy database URL" in refusal
