"""The `gyre` command line: headless work on the simulated or real rig."""

from __future__ import annotations

import typer

from app.commands.jog import jog_command
from app.commands.sim import sim

cli = typer.Typer(no_args_is_help=True, add_completion=False, help=__doc__)
cli.command()(sim)
cli.command("jog")(jog_command)


def main() -> None:
    cli()
