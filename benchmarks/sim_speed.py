"""How many times faster than real time the simulated rig runs with rendering and vision, one core.

Goal (issue 12): ≥ 300× real time, ≤ 2.4 ms per 720 ms revolution, through the real control loop
(physics, rendering, windowed vision, bookkeeping). Also where the time goes, measured inside the
same loop: physics (SimWorld.advance), pose, rendering, detection, and the loop's own work.
Goal (issue 25): `gyre sim` as a user runs it, 2 000 revolutions with `--json`, start-up and output
included, ≥ 400× real time (3.6 s).
The machine is shared, so each figure is the best of several runs, in wall time and in CPU time
(this process's, or the command's). Run: .venv/bin/python benchmarks/sim_speed.py
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import cv2
from results import record  # a sibling script: run as python benchmarks/sim_speed.py

from app.control.programs import ScheduleProgram
from app.rig.simulate import SimSession, sim_session

REVOLUTIONS = 400
REVOLUTION_S = 0.72
FRAMES_PER_REVOLUTION = 8
REPEATS = 5
PLAN = (["a1"] * 30 + ["a0"] * 20) * (REVOLUTIONS // 50)
ROOT = Path(__file__).resolve().parents[1]
CLI_REVOLUTIONS = 2000
CLI_PLAN = ",".join(["a1*30", "a0*20"] * (CLI_REVOLUTIONS // 50))  # PLAN's pattern, 2 000 long
CLI_REPEATS = 3
CLI_TARGET_X_REAL_TIME = 400


def pin_to_one_core() -> None:
    """Measure on one core, as the target says; OpenCV must not spread work either."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    cv2.setNumThreads(1)


class CpuStopwatch:
    """Wraps a callable and adds up the CPU time spent in it."""

    def __init__(self, function: Callable) -> None:
        self.function = function
        self.cpu_s = 0.0

    def __call__(self, *args):
        started = time.process_time()
        try:
            return self.function(*args)
        finally:
            self.cpu_s += time.process_time() - started


def run_plan(session: SimSession) -> tuple[float, float]:
    """Wall and CPU seconds per revolution for PLAN on a settled session."""
    wall, cpu = time.perf_counter(), time.process_time()
    session.run(ScheduleProgram(PLAN))
    return (time.perf_counter() - wall) / len(PLAN), (time.process_time() - cpu) / len(PLAN)


def split_ms(seed: int) -> dict[str, float]:
    """CPU ms per revolution in each part of the rig, timed inside the loop."""
    session = sim_session(seed=seed)
    sim = session.rig.sim
    parts = {
        "physics": (sim.world, "advance"),
        "pose": (sim.world, "pose"),
        "render": (sim.camera.renderer, "render"),
        "detect": (session.loop.detector, "detect"),
    }
    watches = {}
    for name, (owner, method) in parts.items():
        watches[name] = CpuStopwatch(getattr(owner, method))
        setattr(owner, method, watches[name])  # an instance attribute shadows the method
    _, cpu_s = run_plan(session)
    split = {f"{name}_cpu_ms": 1000 * w.cpu_s / len(PLAN) for name, w in watches.items()}
    split["loop_cpu_ms"] = 1000 * cpu_s - sum(split.values())
    return split


def cli_run() -> tuple[float, float]:
    """Wall and CPU seconds of `gyre sim --plan CLI_PLAN --json > /dev/null`, start to exit, on
    this process's core. Its bytecode may be cached, as an installed gyre's is."""
    command = [sys.executable, "-m", "app.cli", "sim", "--plan", CLI_PLAN, "--json"]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    subprocess.run(command, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, check=True)
    wall_s = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu_s = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    return wall_s, cpu_s


def cli_figures() -> dict[str, float]:
    runs = [cli_run() for _ in range(CLI_REPEATS)]
    wall_s, cpu_s = min(wall for wall, _ in runs), min(cpu for _, cpu in runs)
    real_s = CLI_REVOLUTIONS * REVOLUTION_S
    figures = {
        "cli_revolutions": CLI_REVOLUTIONS,
        "cli_wall_s": wall_s,
        "cli_x_real_time": real_s / wall_s,
        "cli_cpu_s": cpu_s,
        "cli_cpu_x_real_time": real_s / cpu_s,
        "cli_target_x_real_time": CLI_TARGET_X_REAL_TIME,
    }
    print(
        f"gyre sim, {CLI_REVOLUTIONS} revolutions --json, start-up included, best of "
        f"{CLI_REPEATS}: {wall_s:.2f} s = {figures['cli_x_real_time']:.0f}× real time (CPU "
        f"{cpu_s:.2f} s = {figures['cli_cpu_x_real_time']:.0f}×; target ≥ "
        f"{CLI_TARGET_X_REAL_TIME}×)"
    )
    return figures


def main() -> dict[str, float]:
    pin_to_one_core()
    runs = [run_plan(sim_session(seed=seed)) for seed in range(REPEATS)]
    wall_ms = 1000 * min(wall for wall, _ in runs)
    cpu_ms = 1000 * min(cpu for _, cpu in runs)
    splits = [split_ms(seed) for seed in range(REPEATS)]
    split = {key: min(s[key] for s in splits) for key in splits[0]}
    figures = {
        "sim_ms_per_revolution": wall_ms,
        "sim_x_real_time": 1000 * REVOLUTION_S / wall_ms,
        "sim_cpu_ms_per_revolution": cpu_ms,
        "sim_cpu_x_real_time": 1000 * REVOLUTION_S / cpu_ms,
        **{f"sim_{key}": value for key, value in split.items()},
    }
    print(
        f"whole rig (physics + rendering + vision + loop), best of {REPEATS} × {REVOLUTIONS} "
        f"revolutions: {wall_ms:.2f} ms per revolution = {figures['sim_x_real_time']:.0f}× real "
        f"time (CPU {cpu_ms:.2f} ms = {figures['sim_cpu_x_real_time']:.0f}×)"
    )
    per_frame = FRAMES_PER_REVOLUTION / 1000
    print(
        f"CPU per revolution: physics {split['physics_cpu_ms']:.2f} ms, pose "
        f"{split['pose_cpu_ms']:.2f} ms, render {split['render_cpu_ms']:.2f} ms "
        f"({split['render_cpu_ms'] / per_frame:.0f} µs per frame), detect "
        f"{split['detect_cpu_ms']:.2f} ms ({split['detect_cpu_ms'] / per_frame:.0f} µs per frame), "
        f"loop and bookkeeping {split['loop_cpu_ms']:.2f} ms"
    )
    return figures | cli_figures()


if __name__ == "__main__":
    record("sim_speed", main())
