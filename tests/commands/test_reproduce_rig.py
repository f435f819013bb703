"""`gyre reproduce --rig FILE` runs the experiment on a variant rig; a bad file is refused first."""

import json
from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from app.commands.reproduce import reproduce
from app.experiments.runs import evaluate, explore
from app.learning import ThresholdPolicy
from app.rig.config import load_rig_config

ROOT = Path(__file__).resolve().parents[2]


def invoke(*args: str):
    app = typer.Typer()
    app.command()(reproduce)
    return CliRunner().invoke(app, list(args))


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ("[sim]\ncord_compliance_m_per_n = 0.001\n", "sim.cord_compliance_m_per_n"),
        ("[sim]\nrotor = 1\n", "sim.rotor"),
        ((ROOT / "examples" / "rig-minissc.toml").read_text(), 'kind = "sim"'),
    ],
)
def test_a_rig_file_the_experiment_cannot_run_on_is_refused_naming_the_option(tmp_path, text, says):
    rig = tmp_path / "rig.toml"
    rig.write_text(text)
    result = invoke("--out", str(tmp_path / "out"), "--quick", "--rig", str(rig))
    assert result.exit_code == 2, result.output
    assert "--rig" in result.output and says in result.output
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_the_experiment_runs_on_the_rig_file_it_is_given(tmp_path):
    rig = ROOT / "docs" / "calibration" / "rigs" / "rotor.toml"
    result = invoke("--out", str(tmp_path / "out"), "--quick", "--rig", str(rig), "--quiet")
    assert result.exit_code == 0, result.output
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    assert results["rig"] == "sim-rotor"


def test_explorations_and_evaluations_run_on_the_rig_they_are_given():
    """A variant's physics reaches both the exploration runs and the evaluation runs."""
    variant = load_rig_config(ROOT / "docs" / "calibration" / "rigs" / "rotor.toml")
    plan = [["a1"] * 4]
    default, rotor = (explore(plan, seed=3, config=c).start[:, 0] for c in (None, variant))
    assert len(default) == len(rotor) and not np.array_equal(default, rotor)
    evaluations = [evaluate(ThresholdPolicy(20.0), 4, seed=3, config=c) for c in (None, variant)]
    assert not np.array_equal(evaluations[0].h_bars, evaluations[1].h_bars)
