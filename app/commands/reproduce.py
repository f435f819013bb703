"""`gyre reproduce`: the paper's experiment end to end on the simulated rig."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from app.commands.extras import require_extra
from app.commands.progress import QuietOption, progress_bars
from app.experiments.reproduce import QUICK, ReproduceSettings
from app.experiments.reproduce import reproduce as run_reproduce


def reproduce(
    out: Annotated[Path, typer.Option(help="Directory for results.json, table1.md, figures.")],
    seed: Annotated[int, typer.Option(help="Seed of the whole experiment.")] = 0,
    quick: Annotated[bool, typer.Option(help="Few revolutions: a smoke run.")] = False,
    quiet: QuietOption = False,
) -> None:
    """Explore, fit α = 0, 1, 2, evaluate each policy and a threshold sweep; write Table 1."""
    require_extra("study", "gyre reproduce")  # its figures: matplotlib
    with progress_bars(quiet) as progress:
        results = run_reproduce(out, seed, QUICK if quick else ReproduceSettings(), progress)
    typer.echo((out / "table1.md").read_text())
    typer.echo(f"wrote {out}/results.json and figures in {results['seconds']} s")
