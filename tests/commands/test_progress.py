"""Progress bars of the long commands: phases with counts and elapsed times, only on a terminal."""

from __future__ import annotations

import io
import os
import pty
import subprocess
import sys

from rich.console import Console
from rich.progress import Progress as Bars

from app.commands.progress import RichProgress, progress_bars
from app.progress import SILENT


def terminal(output: io.StringIO) -> Console:
    return Console(file=output, force_terminal=True, width=120)


def test_each_phase_shows_its_steps_and_elapsed_time_and_stays_when_done() -> None:
    output = io.StringIO()
    with progress_bars(quiet=False, console=terminal(output)) as progress:
        progress.start("explore", 2)
        progress.advance()
        progress.advance()
        progress.start("fit", 15)
        progress.advance(stage="seed 0: grounded 10 states")
    text = output.getvalue()
    assert "explore" in text and "2/2" in text
    assert "15/15" in text  # the last phase completes when the work ends
    assert "0:00:00" in text  # elapsed time of each phase


def test_a_stage_is_shown_beside_its_phase_until_the_phase_ends() -> None:
    with Bars(console=terminal(io.StringIO())) as bars:
        progress = RichProgress(bars)
        progress.start("fit", 15)
        progress.advance(stage="seed 0: grounded 10 states")
        assert bars.tasks[0].description == "fit: seed 0: grounded 10 states"
        progress.finish()
        assert bars.tasks[0].description == "fit" and bars.tasks[0].finished


def test_quiet_or_not_a_terminal_shows_nothing() -> None:
    with progress_bars(quiet=True, console=terminal(io.StringIO())) as progress:
        assert progress is SILENT
    piped = Console(file=io.StringIO(), force_terminal=False)
    with progress_bars(quiet=False, console=piped) as progress:
        assert progress is SILENT


def run_on_a_terminal(*args: str) -> tuple[str, str]:
    """Run `gyre` with stderr on a pseudo-terminal; (stdout, what the terminal showed)."""
    leader, follower = pty.openpty()
    command = [sys.executable, "-m", "app.cli", *args]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=follower, text=True)
    os.close(follower)
    shown = b""
    while True:
        try:
            chunk = os.read(leader, 4096)
        except OSError:  # the terminal closed: the command ended
            break
        if not chunk:
            break
        shown += chunk
    stdout = process.communicate(timeout=120)[0]
    os.close(leader)
    return stdout, shown.decode(errors="replace")


def test_gyre_evaluate_shows_a_bar_on_a_terminal_and_none_under_quiet() -> None:
    stdout, shown = run_on_a_terminal("evaluate", "--threshold", "27", "--revolutions", "5")
    assert "evaluate" in shown and "5/5" in shown
    assert stdout.startswith("H̄ ")  # results stay on stdout, apart from the bars
    stdout, shown = run_on_a_terminal(
        "evaluate", "--threshold", "27", "--revolutions", "5", "--quiet"
    )
    assert "5/5" not in shown and stdout.startswith("H̄ ")


def test_gyre_evaluate_is_quiet_when_not_on_a_terminal() -> None:
    command = [sys.executable, "-m", "app.cli", "evaluate", "--threshold", "27"]
    done = subprocess.run(
        [*command, "--revolutions", "5"], capture_output=True, text=True, check=True
    )
    assert done.stderr == "" and done.stdout.startswith("H̄ ")
