"""The `gyre` command line: headless work on the simulated or real rig."""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping

import click
import typer
from typer.core import TyperGroup

# Each command's function, in the order help lists them. A command's module is imported only
# when that command runs (or help describes it): `gyre sim` then starts without the database,
# the datasets and the learners that the other commands bring.
COMMANDS = {
    "serve": "app.commands.serve:serve",
    "sim": "app.commands.sim:sim",
    "explore": "app.commands.explore:explore",
    "fit": "app.commands.fit:fit",
    "evaluate": "app.commands.evaluate:evaluate",
    "reproduce": "app.commands.reproduce:reproduce",
    "study": "app.commands.study:study",
    "tune": "app.commands.tune:tune",
    "revision": "app.commands.revision:revision",
    "jog": "app.commands.jog:jog_command",
    "export": "app.commands.datasets:export",
    "import": "app.commands.datasets:import_",
    "prune": "app.commands.datasets:prune",
}


class LazyCommands(Mapping[str, click.Command]):
    """Command name → its Click command, built from its function on first look-up; the names
    alone (a mistyped command's suggestion) import nothing."""

    def __init__(self, functions: Mapping[str, str]) -> None:
        self._functions = functions
        self._built: dict[str, click.Command] = {}

    def __getitem__(self, name: str) -> click.Command:
        if name not in self._built:
            module, _, function = self._functions[name].partition(":")
            one = typer.Typer(add_completion=False)
            one.command(name)(getattr(importlib.import_module(module), function))
            self._built[name] = typer.main.get_command(one)
        return self._built[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._functions)

    def __len__(self) -> int:
        return len(self._functions)


class LazyGroup(TyperGroup):
    """The `gyre` group, its commands those of COMMANDS, each loaded when needed."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.commands = LazyCommands(COMMANDS)


cli = typer.Typer(cls=LazyGroup, no_args_is_help=True, add_completion=False, help=__doc__)


@cli.callback()
def gyre() -> None:
    """Nothing to do before a command: each command does its own work."""


def main() -> None:
    cli()


if __name__ == "__main__":
    main()
