"""`gyre sim`'s amplitudes are checked as a rig file's are: within the joint limits."""

import pytest
import typer
from typer.testing import CliRunner

from app.commands.sim import sim


@pytest.mark.parametrize("amplitudes", ["1e9,1e9", "nan,30", "-1,30", "20,61"])
def test_amplitudes_the_joints_cannot_follow_are_refused_naming_the_option(amplitudes):
    app = typer.Typer()
    app.command()(sim)
    result = CliRunner().invoke(app, ["--plan", "a1", "--amplitudes", amplitudes])
    assert result.exit_code == 2, result.output
    assert "--amplitudes" in result.output and "a1_amplitudes_notches" in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
