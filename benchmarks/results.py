"""benchmarks/results.json: each benchmark's figures of one `make bench` run, under its name."""

from __future__ import annotations

import json
import os
import platform
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import psutil

RESULTS = Path(__file__).with_name("results.json")
# The machine's CPU times when the benchmark began (its script imports this module first).
STARTED = psutil.cpu_times()


def steal_percent() -> float | None:
    """The share of this VM's CPU time its host took for others since the benchmark began (Linux
    only; None elsewhere): timing figures measured while it is high are the host's, not Gyre's."""
    now = psutil.cpu_times()
    if not hasattr(now, "steal"):
        return None
    total = sum(now) - sum(STARTED)
    return round(100 * (now.steal - STARTED.steal) / total, 2) if total > 0 else 0.0


def record(benchmark: str, figures: dict[str, Any]) -> None:
    """Store this benchmark's figures (replacing its earlier ones) with when and where."""
    results = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    results[benchmark] = figures | {
        "measured_at": datetime.now(UTC).isoformat(timespec="seconds"),
        "cpus": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "cpu_steal_percent": steal_percent(),
        "python": platform.python_version(),
    }
    RESULTS.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
