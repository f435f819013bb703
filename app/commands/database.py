"""The database a command works on (`--db`, else the server's default) and its runs' videos,
resolved as `gyre serve` resolves them for that database, so that a command and the server
that records into the database agree on where its videos are."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, NoReturn

import typer
from alembic.util import CommandError
from sqlalchemy import make_url
from sqlalchemy.exc import SQLAlchemyError
from sqlalchemy.orm import sessionmaker

from app.commands.serve import serve_settings
from app.storage.db import DatabaseUrlError, cause, make_engine, make_session_factory
from app.storage.migrate import has_schema, upgrade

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


def session_factory(database: Database, *, create: bool = False) -> sessionmaker:
    """Sessions on the database, migrated to head first; one not there yet (a new SQLite file,
    no tables) is made only if `create`, else refused: a mistyped --db makes no database. A
    database that cannot be opened (no driver, not a database, not reachable) is refused in one
    line."""
    where = shown(database.url)
    try:
        if not create and not has_schema(database.url):
            refuse(f"no Gyre database at {where}; give --db the URL of an existing one")
        upgrade(database.url)
        return make_session_factory(make_engine(database.url))
    except DatabaseUrlError as error:
        refuse(f"--db {where}: {error}")
    except (SQLAlchemyError, CommandError) as error:
        refuse(f"cannot open the database at {where}: {cause(error)}")


def shown(url: str) -> str:
    """The URL as a message may show it: without its password."""
    return make_url(url).render_as_string(hide_password=True)


def refuse(message: str) -> NoReturn:
    """End the command with one line on stderr, exit code 1, as its other refusals do."""
    typer.echo(f"gyre: {message}", err=True)
    raise typer.Exit(1)
