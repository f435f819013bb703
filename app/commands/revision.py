"""`gyre revision RUN`: see a run's video again with other vision thresholds, stored as a new run
(its frames and transitions recomputed) that fits like any other."""

from __future__ import annotations

from typing import Annotated, Any

import typer

from app.commands.database import DbOption, VideoDirOption, database, session_factory
from app.service.errors import Conflict, NotFound
from app.service.revision import revise_run
from app.storage.records import MAX_ID
from app.vision.thresholds import VisionThresholds


def _bound(name: str, which: str) -> int | None:
    """A threshold's bound (`ge` or `le`), as VisionThresholds declares it."""
    metadata = VisionThresholds.model_fields[name].metadata
    return next((getattr(item, which) for item in metadata if hasattr(item, which)), None)


def _threshold(name: str, what: str) -> Any:
    """An option for one threshold, within its bounds; left out, the run's recorded value."""
    return Annotated[
        int | None,
        typer.Option(
            min=_bound(name, "ge"), max=_bound(name, "le"), help=f"{what}; default the run's own."
        ),
    ]


def revision(
    run: Annotated[
        int, typer.Argument(min=1, max=MAX_ID, help="The run whose video to see again.")
    ],
    min_brightness: _threshold("min_brightness", "Bright: max(R, G) at least this") = None,
    ball_margin: _threshold("ball_margin", "Ball: G − R at least this") = None,
    max_ball_blue: _threshold("max_ball_blue", "Ball: B at most this") = None,
    patch_margin: _threshold("patch_margin", "Patch: R − G at least this") = None,
    min_blob_px: _threshold("min_blob_px", "Blobs smaller than this (px) are noise") = None,
    db: DbOption = None,
    video_dir: VideoDirOption = None,
) -> None:
    """Re-run the vision on RUN's video with its thresholds changed by the options given; print
    the new run's id (its provenance names RUN and the thresholds: `revision`)."""
    given = {
        "min_brightness": min_brightness,
        "ball_margin": ball_margin,
        "max_ball_blue": max_ball_blue,
        "patch_margin": patch_margin,
        "min_blob_px": min_blob_px,
    }
    change = {name: value for name, value in given.items() if value is not None}
    source = database(db, video_dir)
    with session_factory(source)() as session:
        try:
            derived = revise_run(session, run, change, source.video_dir)
        except (NotFound, Conflict) as error:
            typer.echo(f"revision failed: {error}", err=True)
            raise typer.Exit(1) from None
        thresholds = ", ".join(f"{k} {v}" for k, v in derived.provenance["thresholds"].items())
        typer.echo(f"run {run} re-visioned as run {derived.id} ({thresholds})")
