"""Wall time of the full `gyre reproduce` on this 2-core machine, both cores (target ≤ 30 s)."""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from results import record  # a sibling script: run as python benchmarks/reproduce_time.py

from app.experiments.reproduce import ReproduceSettings, reproduce

TARGET_S = 30.0


def main() -> dict:
    seed = int(sys.argv[1]) if len(sys.argv) > 1 else 0
    settings = ReproduceSettings()
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        results = reproduce(Path(out), seed, settings)
        elapsed = time.perf_counter() - started
        print((Path(out) / "table1.md").read_text())
    print(
        f"gyre reproduce (full, seed {seed}): {elapsed:.1f} s wall on {settings.workers} workers, "
        f"{len(results['oracle'])} oracle thresholds (target ≤ {TARGET_S:.0f} s)"
    )
    return {
        "seed": seed,
        "wall_s": elapsed,
        "workers": settings.workers,
        "oracle_thresholds": len(results["oracle"]),
        "met": elapsed <= TARGET_S,
    }


if __name__ == "__main__":
    record("reproduce_time", main())
