"""The database a command works on (`--db`, else the server's default) and its runs' videos,
resolved as `gyre serve` resolves them for that database, so that a command and the server
that records into the database agree on where its videos are."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import typer
from sqlalchemy.orm import sessionmaker

from app.commands.serve import serve_settings
from app.storage.db import make_engine, make_session_factory
from app.storage.migrate import upgrade

DbOption = Annotated[
    str | None, typer.Option("--db", help="SQLAlchemy database URL [GYRE_DB_URL].")
]
VideoDirOption = Annotated[
    Path | None,
    typer.Option(
        help="Where the runs' videos are; default the server's for the database: `videos` "
        "beside an SQLite file, else DATA_DIR/videos [GYRE_VIDEO_DIR]."
    ),
]


@dataclass(frozen=True)
class Database:
    """A database's URL and its runs' videos' directory."""

    url: str
    video_dir: Path


def database(db: str | None, video_dir: Path | None = None) -> Database:
    """The database `--db` names (else GYRE_DB_URL's, else the default) and the directory of
    its videos: `video_dir` if given, else the server's for that database (app.config)."""
    settings = serve_settings(db_url=db, video_dir=video_dir)
    return Database(settings.db_url, settings.video_dir)


def session_factory(database: Database) -> sessionmaker:
    """Sessions on the database, migrated to head first."""
    upgrade(database.url)
    return make_session_factory(make_engine(database.url))
