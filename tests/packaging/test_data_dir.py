"""Gyre writes into the user's data directory (or GYRE_DATA_DIR / --data-dir), never into the
directory a command runs in, and its start-up line says where."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.commands.serve import serve_settings, where_line
from app.config import Settings


@pytest.fixture
def data_home(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    """The user's data directories (XDG_DATA_HOME, which platformdirs follows on Linux)."""
    monkeypatch.delenv("GYRE_DATA_DIR", raising=False)
    monkeypatch.delenv("GYRE_DB_URL", raising=False)
    monkeypatch.delenv("GYRE_VIDEO_DIR", raising=False)
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "share"))
    monkeypatch.chdir(tmp_path)
    return tmp_path / "share"


def test_the_default_database_is_in_the_users_data_directory(data_home: Path) -> None:
    settings = Settings()
    assert settings.data_dir == data_home / "gyre"
    assert settings.db_url == f"sqlite:///{data_home / 'gyre' / 'gyre.db'}"


def test_gyre_data_dir_and_the_flag_move_it(data_home: Path, monkeypatch) -> None:
    monkeypatch.setenv("GYRE_DATA_DIR", "lab")
    assert Settings().db_url == f"sqlite:///{Path.cwd() / 'lab' / 'gyre.db'}"
    flagged = serve_settings(data_dir=Path("elsewhere"), db_url=None)
    assert flagged.db_url == f"sqlite:///{Path.cwd() / 'elsewhere' / 'gyre.db'}"


def test_a_database_url_given_is_kept(data_home: Path) -> None:
    assert serve_settings(db_url="sqlite:///x.db").db_url == "sqlite:///x.db"


@pytest.mark.video  # the videos' line is the shipped default's
def test_the_start_up_line_says_where_without_a_password(data_home: Path) -> None:
    settings = Settings(db_url="postgresql://gyre:s3cret@db/gyre")
    line = where_line(settings)
    assert line == (
        f"Gyre's data directory: {data_home / 'gyre'}; database: postgresql://gyre:***@db/gyre; "
        f"videos: {data_home / 'gyre' / 'videos'}"
    )
    assert str(data_home / "gyre" / "gyre.db") in where_line(Settings())
