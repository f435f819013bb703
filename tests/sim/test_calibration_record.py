"""docs/calibration.md's variant-rig tables are what the committed records of the tries make.

Every try (benchmarks/calibrate_sim.py --hold-out --record, benchmarks/variant_alpha2.py --record)
is a record in docs/calibration/; the tables are written from them by
benchmarks/calibration_table.py, and each recorded verdict is recomputed from its measurements.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _benchmark(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


table = _benchmark("calibration_table")
calibrate = _benchmark("calibrate_sim")
alpha2 = _benchmark("variant_alpha2")
CALIBRATION_TRIES = json.loads(table.CALIBRATION.read_text())
ALPHA2_TRIES = json.loads(table.ALPHA2.read_text())


def test_the_docs_tables_are_written_from_the_records():
    doc = table.DOC.read_text()
    assert table.rewritten(doc) == doc, "run benchmarks/calibration_table.py"


@pytest.mark.parametrize("index", range(len(CALIBRATION_TRIES)))
def test_each_calibration_verdict_follows_from_its_measurements(index):
    record = CALIBRATION_TRIES[index]
    assert record["hold_out"], "a variant is calibrated with the α = 2 row held out"
    assert "alpha2_row_c_bar" not in record["criteria"]
    assert record["met"] == calibrate.verdicts(record["criteria"])


@pytest.mark.parametrize("index", range(len(ALPHA2_TRIES)))
def test_each_alpha2_verdict_follows_from_its_seeds(index):
    record = ALPHA2_TRIES[index]
    assert len(record["per_seed"]) == record["seeds"]
    assert record["result"] == json.loads(json.dumps(alpha2.verdict(record["per_seed"])))


@pytest.mark.parametrize(
    "rig", sorted((table.RECORDS / "rigs").glob("*.toml")), ids=lambda p: p.stem
)
def test_each_tried_rig_file_is_a_recorded_calibrated_try(rig):
    """The rig files of docs/calibration/rigs/ are the variants that were checked at α = 2, and
    each was calibrated (met criteria 1–5 and the α = 1 row) before."""
    from app.rig.config import load_rig_config

    sim = json.loads(json.dumps(load_rig_config(rig).sim.model_dump(exclude_defaults=True)))
    calibrated = [t for t in CALIBRATION_TRIES if t["sim"] == sim and all(t["met"].values())]
    checked = [t for t in ALPHA2_TRIES if t["sim"] == sim]
    assert calibrated and checked
