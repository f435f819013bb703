"""How many times faster than real time the simulated rig runs with rendering and vision, one core.

Floor 100× (a 720 ms revolution in ≤ 7.2 ms), goal 300×. Also prints where the time goes.
"""

from __future__ import annotations

import os
import time

import cv2

from app.control.programs import ScheduleProgram
from app.rig.simulate import sim_session
from app.vision.detect import detect
from app.vision.thresholds import VisionThresholds
from hardware.sim.rig import build_sim_rig

REVOLUTIONS = 400
REVOLUTION_S = 0.72


def pin_to_one_core() -> None:
    """Measure on one core, as the target says; OpenCV must not spread work either."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    cv2.setNumThreads(1)


def per_call_us(function, *args, repeat: int = 2000) -> float:
    started = time.perf_counter()
    for _ in range(repeat):
        function(*args)
    return 1e6 * (time.perf_counter() - started) / repeat


def main() -> None:
    pin_to_one_core()
    plan = (["a1"] * 30 + ["a0"] * 20) * (REVOLUTIONS // 50)
    session = sim_session(seed=0)
    started = time.perf_counter()
    session.run(ScheduleProgram(plan))
    wall_s = time.perf_counter() - started
    per_revolution_ms = 1000 * wall_s / len(plan)
    print(
        f"whole rig (physics + rendering + vision + loop): {per_revolution_ms:.2f} ms per "
        f"revolution = {REVOLUTION_S * len(plan) / wall_s:.0f}× real time"
    )

    rig = build_sim_rig(seed=1)
    rig.servo.write((147, 127))
    physics_ms = per_call_us(rig.advance, REVOLUTION_S, repeat=200) / 1000
    frame = rig.camera.read_latest().image
    pose = rig.world.pose()
    render_us = per_call_us(rig.camera.renderer.render, pose)
    thresholds = VisionThresholds()
    detect_us = per_call_us(detect, frame, thresholds)
    print(
        f"physics {physics_ms:.2f} ms per revolution; per frame: render {render_us:.0f} µs, "
        f"detect {detect_us:.0f} µs ({frame.shape[1]}×{frame.shape[0]} px)"
    )


if __name__ == "__main__":
    main()
