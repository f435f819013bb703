"""Progress of long work (experiments, fits), told as phases of steps to whoever shows it."""

from __future__ import annotations

from typing import Protocol


class Progress(Protocol):
    """Where long work reports how far it is; the CLI shows it as rich progress bars."""

    def start(self, phase: str, total: int) -> None:
        """Begin a phase of `total` steps; the phase before it is complete."""
        ...

    def advance(self, steps: int = 1, stage: str | None = None) -> None:
        """`steps` more steps of the current phase are done; `stage` names what it does now."""
        ...


class Silent:
    """Progress told to no one: the default of every function that reports it."""

    def start(self, phase: str, total: int) -> None:
        pass

    def advance(self, steps: int = 1, stage: str | None = None) -> None:
        pass


SILENT = Silent()
