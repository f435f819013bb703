"""`gyre reproduce`: the paper's experiment end to end on the simulated rig."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from app.commands.extras import require_extra
from app.commands.progress import QuietOption, progress_bars
from app.experiments.reproduce import QUICK, ReproduceSettings
from app.experiments.reproduce import reproduce as run_reproduce
from app.rig.config import RigConfig, RigConfigError, load_rig_config


def reproduce(
    out: Annotated[Path, typer.Option(help="Directory for results.json, table1.md, figures.")],
    seed: Annotated[int, typer.Option(help="Seed of the whole experiment.")] = 0,
    quick: Annotated[bool, typer.Option(help="Few revolutions: a smoke run.")] = False,
    rig: Annotated[
        Path | None,
        typer.Option(help="A simulated rig's TOML file (a variant rig); default the calibrated."),
    ] = None,
    quiet: QuietOption = False,
) -> None:
    """Explore, fit α = 0, 1, 2, evaluate each policy and a threshold sweep; write Table 1."""
    require_extra("study", "gyre reproduce")  # its figures: matplotlib
    config = simulated_rig(rig)
    with progress_bars(quiet) as progress:
        settings = QUICK if quick else ReproduceSettings()
        results = run_reproduce(out, seed, settings, progress, config=config)
    typer.echo((out / "table1.md").read_text())
    typer.echo(f"wrote {out}/results.json and figures in {results['seconds']} s")


def simulated_rig(path: Path | None) -> RigConfig | None:
    """The simulated rig a rig file describes, or a one-line refusal naming --rig."""
    if path is None:
        return None
    try:
        config = load_rig_config(path)
    except RigConfigError as error:
        raise typer.BadParameter(str(error), param_hint="--rig") from None
    if config.kind != "sim":
        raise typer.BadParameter(
            f'{path}: the experiment runs on a simulated rig (kind = "sim")', param_hint="--rig"
        )
    return config
