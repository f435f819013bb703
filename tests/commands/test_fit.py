"""`gyre explore` writes every feature; `gyre fit --features` fits on the chosen ones."""

import csv
import json

import pytest
from typer.testing import CliRunner

from app.cli import cli
from app.vision.features import FEATURE_NAMES


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    path = tmp_path_factory.mktemp("fit") / "data.csv"
    result = CliRunner().invoke(
        cli, ["explore", "--out", str(path), "--runs", "1", "--k-max", "6", "--seed", "2"]
    )
    assert result.exit_code == 0, result.output
    return path


def test_explore_writes_every_feature(data):
    with data.open() as handle:
        header = next(csv.reader(handle))
    for name in FEATURE_NAMES:
        assert name in header and f"start_{name}" in header


def test_fit_on_chosen_features(data, tmp_path):
    out = tmp_path / "model.json"
    args = ["fit", str(data), "--states", "6", "--seeds", "1", "--out", str(out)]
    result = CliRunner().invoke(cli, [*args, "--features", "h_bar,phase", "--method", "kmeans"])
    assert result.exit_code == 0, result.output
    assert "features h_bar, phase_cos, phase_sin" in result.output
    model = json.loads(out.read_text())
    assert model["features"] == ["h_bar", "phase_cos", "phase_sin"]
    assert len(model["seed_models"][0]["centers"][0]) == 3
    assert model["theta"] is None  # a state table over three columns, no threshold on H̄
    paper = CliRunner().invoke(cli, args)
    assert paper.exit_code == 0 and "θ = " in paper.output
    assert json.loads(out.read_text())["features"] == ["h_bar"]


def test_fit_names_a_bad_feature(data):
    result = CliRunner().invoke(cli, ["fit", str(data), "--features", "h_bar,speed"])
    assert result.exit_code != 0 and "speed" in result.output
