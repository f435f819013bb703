"""`gyre tune`: a learner's hyperparameters, searched on seeds a study does not report."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from app.commands.extras import require_extra
from app.commands.progress import QuietOption, progress_bars
from app.commands.study import grid_file
from app.config import data_dir
from app.experiments.study_grid import GridError, load_grid


def tune(
    grid: Annotated[
        str, typer.Option(help="A shipped snapshot grid (sample-efficiency) or a grid TOML's path.")
    ],
    learner: Annotated[
        str, typer.Option(help="The learner to tune: fitted_q, q_learning, tile_q or ppo.")
    ],
    trials: Annotated[int, typer.Option(min=1, help="Trials in all (those in OUT count).")] = 16,
    features: Annotated[
        str | None,
        typer.Option(help="Its configuration's features, e.g. h_bar+h_std; default the first."),
    ] = None,
    seeds: Annotated[
        str, typer.Option(help="Tuning seeds, comma-separated: none of the grid's reported ones.")
    ] = "900,901",
    alpha: Annotated[float, typer.Option(min=0, help="The cost weight α tuned at.")] = 1.0,
    budget: Annotated[
        int, typer.Option(min=1, help="Revolutions of experience each trial learns up to.")
    ] = 10_000,
    out: Annotated[
        Path | None,
        typer.Option(
            help="Directory of the search (resumable); default tuning/GRID in the data dir."
        ),
    ] = None,
    jobs: Annotated[int, typer.Option(min=1, help="Worker processes (one per seed at most).")] = 2,
    quiet: QuietOption = False,
) -> None:
    """Search the learner's settings with Optuna; write OUT/LEARNER.json (every trial, the
    best) and print the best as the grid's [settings.LEARNER] table."""
    require_extra("study", "gyre tune")
    from app.experiments.tuning import TuningError, search_of, settings_toml
    from app.experiments.tuning import tune as run_tune

    path = grid_file(grid)
    try:
        loaded = load_grid(path)
    except GridError as error:
        raise typer.BadParameter(str(error), param_hint="--grid") from None
    if learner == "ppo":
        require_extra("rl", "gyre tune of PPO")
    try:
        numbers = tuple(int(s) for s in seeds.split(","))
    except ValueError:
        raise typer.BadParameter(f"not comma-separated integers: {seeds!r}", "--seeds") from None
    names = None if features is None else tuple(features.split("+"))
    try:
        search = search_of(loaded, learner, names, numbers, alpha, budget)
    except TuningError as error:
        raise typer.BadParameter(str(error), param_hint=f"--{error.field}") from None
    if out is None:
        out = data_dir() / "tuning" / path.stem.removeprefix("study-")
    with progress_bars(quiet) as progress:
        result = run_tune(search, trials, out, jobs, progress)
    typer.echo(
        f"{len(result['trials'])} trials of {learner}, {result['cpu_seconds'] / 60:.0f} CPU-min, "
        f"best mean R̄ {result['best']['score']:.3f} (defaults {result['untuned']['score']:.3f})"
        f" → {out / f'{learner}.json'}"
    )
    typer.echo(settings_toml(result), nl=False)
