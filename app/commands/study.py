"""`gyre study`: a grid of learners on the simulated rig, judged against the best threshold."""

from __future__ import annotations

import json
import shlex
import time
from pathlib import Path
from typing import Annotated

import typer

from app.commands.progress import QuietOption, progress_bars
from app.experiments.study import run_study, settings_of
from app.experiments.study_curves_report import within_markdown, write_curve_figure
from app.experiments.study_grid import GridError, load_grid
from app.experiments.study_report import summary_markdown, write_cells, write_figures


def study(
    grid: Annotated[Path, typer.Option(help="Grid TOML (see examples/study-default.toml).")],
    out: Annotated[Path, typer.Option(help="Directory for cells, summary.md and figures.")],
    jobs: Annotated[int, typer.Option(min=1, help="Local worker processes (joblib, loky).")] = 2,
    scheduler: Annotated[
        str | None, typer.Option(help="Run on a Dask cluster: tcp://HOST:PORT of its scheduler.")
    ] = None,
    quick: Annotated[bool, typer.Option(help="The grid at smoke-test size.")] = False,
    quiet: QuietOption = False,
) -> None:
    """Explore, fit and evaluate every cell; finished cells in OUT are kept (a rerun resumes)."""
    try:
        settings = load_grid(grid, quick)
    except GridError as error:
        raise typer.BadParameter(str(error), param_hint="--grid") from None
    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    try:
        with progress_bars(quiet) as progress:
            rows = run_study(settings, out, jobs, scheduler, progress)
    except ValueError as error:
        raise typer.BadParameter(str(error), param_hint="--out") from None
    command = shlex.join(["gyre", "study", "--grid", str(grid), "--out", str(out)])
    command += " --quick" * quick
    write_cells(rows, out)
    summary = summary_markdown(rows, command)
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
