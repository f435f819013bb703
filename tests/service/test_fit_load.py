"""Goal 4 of issue 21, smaller: benchmarks/fit_load.py on 20 000 stored transitions (make bench
runs it on 200 000) with its 25 concurrent fits, 50 WebSocket viewers and an exploration at real
time. Every fit answers 201, 202 or 429; no revolution is lost; no e-stop. The loop's tick error
(≤ 1 ms at p99) is a speed target: make bench holds it on a quiet machine, not this test."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.service.server import free_port

pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]
BENCHMARK = Path(__file__).resolve().parents[2] / "benchmarks" / "fit_load.py"


def test_a_labs_fits_cost_the_rig_no_revolution_and_no_stop() -> None:
    command = [sys.executable, str(BENCHMARK), "--transitions", "20000", "--revolutions", "80"]
    command += ["--port", str(free_port()), "--json", "--no-record"]
    root = str(BENCHMARK.parents[1])
    environment = os.environ | {
        "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])
    }
    done = subprocess.run(command, env=environment, capture_output=True, text=True, timeout=880)
    assert done.returncode == 0, done.stderr
    figures = json.loads(done.stdout.splitlines()[-1])
    print(done.stdout)
    assert set(figures["answers"]) <= {"201", "202", "429"} and figures["server_errors"] == 0
    assert "429" in figures["answers"]  # 25 fits are more than one running and 8 waiting
    assert figures["exploration_status"] == "completed" and figures["estop_reason"] is None
    assert figures["revolutions_done"] == 80
    assert figures["transitions_recorded"] == figures["revolutions_broadcast_min"] == 80
