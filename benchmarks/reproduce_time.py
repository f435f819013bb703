"""Wall time of the full `gyre reproduce` (target ≤ 120 s on this 2-core machine, goal ≤ 30 s)."""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from app.experiments.reproduce import ReproduceSettings, reproduce


def main() -> None:
    seed = int(sys.argv[1]) if len(sys.argv) > 1 else 0
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        reproduce(Path(out), seed, ReproduceSettings())
        elapsed = time.perf_counter() - started
        print((Path(out) / "table1.md").read_text())
    print(f"gyre reproduce (full, seed {seed}): {elapsed:.1f} s wall")


if __name__ == "__main__":
    main()
