"""The `gyre` command line: headless work on the simulated or real rig."""

from __future__ import annotations

import typer

from app.commands.datasets import export, import_, prune
from app.commands.evaluate import evaluate
from app.commands.explore import explore
from app.commands.fit import fit
from app.commands.jog import jog_command
from app.commands.reproduce import reproduce
from app.commands.revision import revision
from app.commands.serve import serve
from app.commands.sim import sim
from app.commands.study import study

cli = typer.Typer(no_args_is_help=True, add_completion=False, help=__doc__)
for command in (serve, sim, explore, fit, evaluate, reproduce, study, revision):
    cli.command()(command)
cli.command("jog")(jog_command)
cli.command("export")(export)
cli.command("import")(import_)
cli.command("prune")(prune)


def main() -> None:
    cli()


if __name__ == "__main__":
    main()
