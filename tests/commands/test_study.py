"""`gyre study`'s errors: a bad --out is named as such, and a cell's own error by what it is."""

from pathlib import Path

import typer
from typer.testing import CliRunner

from app.commands import study as study_command
from app.experiments import study as study_runner

GRID = Path(__file__).parents[2] / "examples" / "study-default.toml"


def cli() -> typer.Typer:
    app = typer.Typer()
    app.command()(study_command.study)
    return app


def test_an_out_holding_another_grid_is_a_bad_out(tmp_path):
    out = tmp_path / "study"
    out.mkdir()
    (out / "grid.json").write_text("{}")
    result = CliRunner().invoke(cli(), ["--grid", str(GRID), "--out", str(out), "--quick"])
    assert result.exit_code == 2
    assert "--out" in result.stderr and "another grid" in result.stderr


def test_a_cells_value_error_is_named_not_blamed_on_out(tmp_path, monkeypatch):
    def failing_cell(*args, **kwargs):
        raise ValueError("n_samples=2 should be >= n_clusters=4.")

    monkeypatch.setattr(study_runner, "run_study", failing_cell)
    result = CliRunner().invoke(cli(), ["--grid", str(GRID), "--out", str(tmp_path / "s")])
    assert result.exit_code == 1
    assert result.stderr.strip() == (
        "gyre study: a cell failed: ValueError: n_samples=2 should be >= n_clusters=4."
    )
    assert "--out" not in result.stderr
