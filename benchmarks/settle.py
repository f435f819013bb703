"""H̄ of the simulated ball left at rest, and of a ball coasting down from the a1 orbit: what the
[settle] rest band (app.rig.config.SettleSection) is chosen from. Recorded as `settle` in
benchmarks/results.json (docs/safety.md quotes it).

    .venv/bin/python benchmarks/settle.py
"""

from __future__ import annotations

import numpy as np
from results import record  # a sibling script: run as python benchmarks/settle.py

from app.control.programs import ScheduleProgram
from app.rig.config import SettleSection
from app.rig.simulate import sim_session

SEEDS = range(8)
REST_REVOLUTIONS = 40


def main() -> None:
    band = SettleSection().rest_h_bar_px
    at_rest, to_band = [], []
    for seed in SEEDS:
        session = sim_session(seed=seed)
        rest = session.run(ScheduleProgram(["a0"] * REST_REVOLUTIONS, label="rest"))
        at_rest += [r.features.h_bar for r in rest]
        session.run(ScheduleProgram(["a1"] * 40, label="orbit"))
        coast = [r.features.h_bar for r in session.run(ScheduleProgram(["a0"] * 60, label="a0"))]
        in_band = [i for i in range(1, len(coast)) if max(coast[i - 1 : i + 1]) <= band]
        to_band.append(in_band[0] + 1 if in_band else None)
    print(
        f"ball at rest, {REST_REVOLUTIONS} revolutions × {len(SEEDS)} seeds: H̄ median "
        f"{np.median(at_rest):.2f} px, p95 {np.percentile(at_rest, 95):.2f}, max {max(at_rest):.2f}"
    )
    print(f"from the a1 orbit, revolutions of a0 until two in a row <= {band} px: {to_band}")
    record(
        "settle",
        {
            "seeds": len(SEEDS),
            "rest_band_px": band,
            "rest_h_bar_median_px": float(np.median(at_rest)),
            "rest_h_bar_p95_px": float(np.percentile(at_rest, 95)),
            "rest_h_bar_max_px": float(max(at_rest)),
            "revolutions_to_band": to_band,
        },
    )


if __name__ == "__main__":
    main()
