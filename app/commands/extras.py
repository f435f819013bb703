"""The optional extras of pyproject.toml, by the modules they bring, and the one line a command
says when its extra is not installed (rather than a traceback from deep inside an import)."""

from __future__ import annotations

import importlib

import typer

EXTRAS: dict[str, tuple[str, ...]] = {
    "study": ("dask", "distributed", "matplotlib", "gymnasium", "optuna"),
    "gym": ("gymnasium",),
    "rl": ("gymnasium", "stable_baselines3", "torch"),
}


def missing_extra_message(extra: str, what: str) -> str:
    return f"{what} needs the {extra} extra: pip install 'gyre[{extra}]'"


def require_extra(extra: str, command: str) -> None:
    """End `command` with one line naming `extra` when one of its modules cannot be imported."""
    for module in EXTRAS[extra]:
        try:
            importlib.import_module(module)
        except ImportError:
            typer.echo(missing_extra_message(extra, command), err=True)
            raise typer.Exit(1) from None
