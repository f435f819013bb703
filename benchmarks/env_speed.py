"""Steps per second of BallSwing-v0 on one core (a step is a revolution: 8 rendered frames).

Target ≥ 300 steps per second per core. Run: .venv/bin/python benchmarks/env_speed.py
"""

from __future__ import annotations

import os
import time

import cv2
import numpy as np
from results import record  # a sibling script: run as python benchmarks/env_speed.py

from app.envs import BallSwingEnv

STEPS = 2000
EPISODE_REVOLUTIONS = 200
TARGET_STEPS_PER_S = 300.0


def main() -> dict[str, float]:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    cv2.setNumThreads(1)
    env = BallSwingEnv(max_revolutions=EPISODE_REVOLUTIONS)
    actions = np.random.default_rng(0).integers(0, 2, STEPS)
    started = time.perf_counter()
    env.reset(seed=0)
    for action in actions:
        *_, truncated, _ = env.step(int(action))
        if truncated:
            env.reset()
    elapsed = time.perf_counter() - started
    env.close()
    rate = STEPS / elapsed
    print(
        f"BallSwing-v0: {rate:.0f} steps/s on one core ({1000 / rate:.2f} ms per revolution, "
        f"resets every {EPISODE_REVOLUTIONS} included; target ≥ {TARGET_STEPS_PER_S:.0f})"
    )
    return {"env_steps_per_s": rate}


if __name__ == "__main__":
    record("env_speed", main())
