"""`gyre export`, `gyre import` and `gyre prune`: runs as a dataset (Parquet tables, videos and a
JSON manifest), as MCAP or as a LeRobot dataset, and a lab database kept small."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from app.commands.database import Database, DbOption, VideoDirOption, database, session_factory
from app.commands.options import parse_ids
from app.service.scratch import removed_on_failure
from app.storage.datasets import DatasetError, export_dataset, import_dataset
from app.storage.lerobot_export import export_lerobot
from app.storage.mcap_export import McapTimeError, export_mcap
from app.storage.prune import MAX_AGE_DAYS, prune_frames
from app.storage.recorder import import_spill
from app.storage.records import MAX_ID
from app.storage.spill import SpillError, is_spill_file, mark_imported
from app.storage.video_files import remove_files


class ExportFormat(StrEnum):
    PARQUET = "parquet"
    MCAP = "mcap"
    LEROBOT = "lerobot"


def export(
    runs: Annotated[str, typer.Option(help="Run ids, comma-separated: 1,2,5.")],
    out: Annotated[
        Path,
        typer.Option(help="The dataset's new or empty directory; for mcap, a new .mcap file."),
    ],
    format: Annotated[
        ExportFormat,
        typer.Option(
            help="parquet: a dataset for `gyre import`; mcap: one run for Foxglove; lerobot: "
            "the runs as a LeRobot dataset (docs/lerobot.md)."
        ),
    ] = ExportFormat.PARQUET,
    db: DbOption = None,
    video_dir: VideoDirOption = None,
) -> None:
    """Write runs as a dataset (transitions.parquet, frames.parquet, their videos and
    manifest.json), one run as an MCAP file (docs/foxglove.md), or runs as a LeRobot dataset."""
    run_ids = parse_ids(runs, "--runs", MAX_ID)
    source = database(db, video_dir)
    if format is ExportFormat.MCAP:
        _export_mcap(run_ids, out, source)
        return
    if format is ExportFormat.LEROBOT:
        _export_lerobot(run_ids, out, source)
        return
    with session_factory(source).begin() as session:
        try:
            manifest = export_dataset(session, run_ids, out, source.video_dir)
        except DatasetError as error:
            typer.echo(f"export failed: {error}", err=True)
            raise typer.Exit(1) from None
    rows = ", ".join(
        f"{manifest['files'][name]['rows']} {name}" for name in ("transitions", "frames")
    )
    typer.echo(
        f"{len(manifest['runs'])} runs ({rows}, {len(manifest['files']['videos'])} videos) → {out}"
    )


def _export_mcap(run_ids: list[int], out: Path, source: Database) -> None:
    if len(run_ids) != 1:
        raise typer.BadParameter("an MCAP file holds one run: give one id", param_hint="--runs")
    if out.exists() or out.is_symlink():
        typer.echo(f"export failed: {out} exists; give a new file", err=True)
        raise typer.Exit(1)
    with session_factory(source)() as session, removed_on_failure(out):
        try:
            written = export_mcap(session, run_ids[0], out, source.video_dir)
        except (LookupError, McapTimeError) as error:
            typer.echo(f"export failed: {error.args[0]}", err=True)
            raise typer.Exit(1) from None
    counts = ", ".join(f"{n} {topic}" for topic, n in written.messages.items())
    typer.echo(f"run {run_ids[0]} ({counts}) → {out}")


def _export_lerobot(run_ids: list[int], out: Path, source: Database) -> None:
    with session_factory(source)() as session:
        try:
            written = export_lerobot(session, run_ids, out, source.video_dir)
        except DatasetError as error:
            typer.echo(f"export failed: {error}", err=True)
            raise typer.Exit(1) from None
    typer.echo(
        f"{written.episodes} episodes ({written.frames} frames, tasks: "
        f"{'; '.join(written.tasks)}) → {out}"
    )


def import_(
    directory: Annotated[
        Path,
        typer.Argument(help="A dataset written by `gyre export`, or a recorder's spill file."),
    ],
    db: DbOption = None,
    video_dir: VideoDirOption = None,
) -> None:
    """Load a dataset into a Gyre database, with new run ids, its videos and its provenance
    kept; or the records a server spilled (`…spill.jsonl`), into the runs they belong to."""
    target = database(db, video_dir)
    if is_spill_file(directory):
        with session_factory(target).begin() as session:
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
    with session_factory(target, create=True).begin() as session:  # a dataset may make one
        try:
            new_ids = import_dataset(session, directory, target.video_dir)
        except DatasetError as error:
            typer.echo(f"import failed, nothing imported: {error}", err=True)
            raise typer.Exit(1) from None
    typer.echo("imported runs " + ", ".join(f"{old} as {new}" for old, new in new_ids.items()))


def prune(
    frames_older_than: Annotated[
        float,
        typer.Option(
            min=0.0,
            max=MAX_AGE_DAYS,
            help="Drop the frames and videos of runs that ended this many days ago.",
        ),
    ],
    db: DbOption = None,
    video_dir: VideoDirOption = None,
) -> None:
    """Delete old runs' frames and videos; their transitions, and so every fit, stay."""
    target = database(db, video_dir)
    with session_factory(target).begin() as session:
        pruned = prune_frames(session, frames_older_than, target.video_dir)
    files, freed = remove_files(pruned.videos)
    typer.echo(
        f"deleted {pruned.frames} frames and {files} videos ({freed / 1e6:.1f} MB) of "
        f"{pruned.runs} runs; their transitions are kept"
    )
