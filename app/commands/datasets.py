"""`gyre export`, `gyre import` and `gyre prune`: runs as a dataset (Parquet tables and a JSON
manifest), and a lab database kept small."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from app.config import Settings
from app.storage.datasets import DatasetError, export_dataset, import_dataset
from app.storage.db import make_engine, make_session_factory
from app.storage.migrate import upgrade
from app.storage.prune import prune_frames
from app.storage.recorder import import_spill
from app.storage.spill import SpillError, is_spill_file, mark_imported

DbOption = Annotated[
    str | None, typer.Option("--db", help="SQLAlchemy database URL [GYRE_DB_URL].")
]


def export(
    runs: Annotated[str, typer.Option(help="Run ids, comma-separated: 1,2,5.")],
    out: Annotated[Path, typer.Option(help="Directory to write the dataset into.")],
    db: DbOption = None,
) -> None:
    """Write runs as a dataset: transitions.parquet, frames.parquet and manifest.json."""
    try:
        run_ids = [int(part) for part in runs.split(",") if part.strip()]
    except ValueError:
        raise typer.BadParameter(f"expected run ids like 1,2, got {runs!r}") from None
    with _session_factory(db).begin() as session:
        try:
            manifest = export_dataset(session, run_ids, out)
        except DatasetError as error:
            typer.echo(f"export failed: {error}", err=True)
            raise typer.Exit(1) from None
    rows = ", ".join(f"{entry['rows']} {name}" for name, entry in manifest["files"].items())
    typer.echo(f"{len(manifest['runs'])} runs ({rows}) → {out}")


def import_(
    directory: Annotated[
        Path,
        typer.Argument(help="A dataset written by `gyre export`, or a recorder's spill file."),
    ],
    db: DbOption = None,
) -> None:
    """Load a dataset into a Gyre database, with new run ids and its provenance kept; or the
    records a server spilled (`…spill.jsonl`), into the runs they belong to."""
    if is_spill_file(directory):
        with _session_factory(db).begin() as session:
            try:
                written, there = import_spill(session, directory)
            except SpillError as error:
                typer.echo(f"import failed, nothing imported: {error}", err=True)
                raise typer.Exit(1) from None
        done = mark_imported(directory)
        typer.echo(
            f"imported {written} spilled records from {directory} ({there} were already "
            f"stored); the file is now {done.name}"
        )
        return
    with _session_factory(db).begin() as session:
        try:
            new_ids = import_dataset(session, directory)
        except DatasetError as error:
            typer.echo(f"import failed, nothing imported: {error}", err=True)
            raise typer.Exit(1) from None
    typer.echo("imported runs " + ", ".join(f"{old} as {new}" for old, new in new_ids.items()))


def prune(
    frames_older_than: Annotated[
        float, typer.Option(min=0.0, help="Drop the frames of runs that ended this many days ago.")
    ],
    db: DbOption = None,
) -> None:
    """Delete old runs' frames; their transitions, and so every fit, stay."""
    with _session_factory(db).begin() as session:
        runs, frames = prune_frames(session, frames_older_than)
    typer.echo(f"deleted {frames} frames of {runs} runs; their transitions are kept")


def _session_factory(db: str | None):
    url = db or Settings().db_url
    upgrade(url)
    return make_session_factory(make_engine(url))
