"""benchmarks/results.json: each benchmark's figures of one `make bench` run, under its name."""

from __future__ import annotations

import json
import os
import platform
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).with_name("results.json")


def record(benchmark: str, figures: dict[str, Any]) -> None:
    """Store this benchmark's figures (replacing its earlier ones) with when and where."""
    results = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    results[benchmark] = figures | {
        "measured_at": datetime.now(UTC).isoformat(timespec="seconds"),
        "cpus": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "python": platform.python_version(),
    }
    RESULTS.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
