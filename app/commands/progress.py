"""Progress bars for the long commands: a rich bar per phase, on stderr, only on a terminal."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.progress import Progress as Bars

from app.progress import SILENT, Progress

QuietOption = Annotated[bool, typer.Option("--quiet", "-q", help="No progress bars.")]


class RichProgress:
    """Each phase a bar that stays when done, with the time the phase took."""

    def __init__(self, bars: Bars) -> None:
        self._bars = bars
        self._task: TaskID | None = None
        self._phase = ""

    def start(self, phase: str, total: int) -> None:
        self.finish()
        self._phase = phase
        self._task = self._bars.add_task(phase, total=total)

    def advance(self, steps: int = 1, stage: str | None = None) -> None:
        if self._task is not None:
            description = self._phase if stage is None else f"{self._phase}: {stage}"
            self._bars.update(self._task, advance=steps, description=description)

    def finish(self) -> None:
        """Complete the current phase (its clock stops), as a new phase or the end does."""
        if self._task is not None:
            total = self._bars.tasks[self._task].total
            self._bars.update(self._task, completed=total, description=self._phase)
            self._task = None


@contextmanager
def progress_bars(quiet: bool, console: Console | None = None) -> Iterator[Progress]:
    """Progress shown as bars on stderr; silent under --quiet or when stderr is no terminal."""
    console = console or Console(stderr=True)
    if quiet or not console.is_terminal:
        yield SILENT
        return
    columns = (
        TextColumn("{task.description:<48}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    )
    with Bars(*columns, console=console) as bars:
        progress = RichProgress(bars)
        yield progress
        progress.finish()
