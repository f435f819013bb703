"""`gyre study`: a grid of learners on the simulated rig, judged against the best threshold."""

from __future__ import annotations

import json
import shlex
import time
from pathlib import Path
from typing import Annotated, Any

import typer

from app.commands.extras import require_extra
from app.commands.progress import QuietOption, progress_bars
from app.config import data_dir
from app.control.loop import describe
from app.experiments.study_grid import Grid, GridError, load_grid
from app.shipped import shipped_grids


def grid_file(grid: str) -> Path:
    """A shipped grid by name (default, sample-efficiency), or a grid file's path."""
    path = Path(grid)
    if path.is_file():
        return path
    if (shipped := shipped_grids().get(grid)) is not None:
        return shipped
    names = ", ".join(shipped_grids())
    raise typer.BadParameter(
        f"no grid file {grid!r}, and no shipped grid of that name ({names})", param_hint="--grid"
    )


def unfinished_note(grid: Grid, rows: list[dict]) -> str:
    """The sentence a report of a stopped study ends with: the configurations it leaves out."""
    from app.experiments.study_report import CONFIG_COLUMNS

    def key(*config: Any) -> tuple:
        *names, budget = config
        return (*names, budget if grid.snapshots is None else 0)

    done = {key(*(r[c] for c in CONFIG_COLUMNS[:-1])) for r in rows}
    configs = grid.configs()
    left = [
        c.label
        for c in configs
        if key(c.learner, "+".join(c.features), c.grounding, c.n_states, c.exploration, c.budget)
        not in done
    ]
    return (
        f"\nThe study was stopped early: {len(configs) - len(left)} of {len(configs)} "
        f"configurations have every seed done; not finished: {'; '.join(left) or 'none'}.\n"
    )


def study(
    grid: Annotated[
        str,
        typer.Option(
            help="A shipped grid, default or sample-efficiency (examples/study-NAME.toml), or "
            "the path of a grid TOML."
        ),
    ],
    out: Annotated[
        Path | None,
        typer.Option(
            help="Directory for cells, summary.md and figures; default studies/GRID (quick: "
            "GRID-quick) in the data directory [GYRE_DATA_DIR]."
        ),
    ] = None,
    jobs: Annotated[int, typer.Option(min=1, help="Local worker processes (joblib, loky).")] = 2,
    scheduler: Annotated[
        str | None, typer.Option(help="Run on a Dask cluster: tcp://HOST:PORT of its scheduler.")
    ] = None,
    quick: Annotated[bool, typer.Option(help="The grid at smoke-test size.")] = False,
    finished_only: Annotated[
        bool,
        typer.Option(help="Run nothing: report the configurations with every seed done in OUT."),
    ] = False,
    quiet: QuietOption = False,
) -> None:
    """Explore, fit and evaluate every cell; finished cells in OUT are kept (a rerun resumes).
    Writes cells.csv (and .parquet), oracle.csv, summary.md, settings.json and figures."""
    require_extra("study", "gyre study")
    from app.experiments.study import StudyOutError, oracle_of, run_study, settings_of
    from app.experiments.study_curves_report import within_markdown, write_curve_figure
    from app.experiments.study_report import summary_markdown, write_cells, write_figures

    path = grid_file(grid)
    try:
        settings = load_grid(path, quick)
    except GridError as error:
        raise typer.BadParameter(str(error), param_hint="--grid") from None
    if any(config.learner == "ppo" for config in settings.configs()):
        require_extra("rl", "gyre study of a grid with PPO")
    if out is None:
        out = data_dir() / "studies" / (path.stem.removeprefix("study-") + "-quick" * quick)
    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    try:
        with progress_bars(quiet) as progress:
            rows = run_study(settings, out, jobs, scheduler, progress, finished_only)
    except StudyOutError as error:
        raise typer.BadParameter(str(error), param_hint="--out") from None
    except ValueError as error:  # a cell's own error: the finished cells in OUT are kept
        typer.echo(f"gyre study: a cell failed: {describe(error)}", err=True)
        raise typer.Exit(code=1) from None
    command = shlex.join(["gyre", "study", "--grid", str(grid), "--out", str(out)])
    command += " --quick" * quick + " --finished-only" * finished_only
    write_cells(rows, oracle_of(settings, out), out)
    summary = summary_markdown(rows, command)
    if finished_only:
        summary += unfinished_note(settings, rows)
    if settings.snapshots is None:
        figures = write_figures(rows, out)
    else:
        summary += "\n## Experience to come within 3 % of the best fixed threshold\n\n"
        summary += within_markdown(rows, settings.alphas)
        figures = [write_curve_figure(rows, settings.alphas, out / "fig_sample_efficiency.png")]
    (out / "summary.md").write_text(summary)
    (out / "settings.json").write_text(json.dumps(settings_of(settings), indent=2, default=str))
    typer.echo(
        f"{len(rows)} cells in {time.perf_counter() - started:.0f} s → {out}/cells.parquet, "
        f"cells.csv, summary.md, {len(figures)} figures"
    )
