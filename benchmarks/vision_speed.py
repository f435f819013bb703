"""Vision per frame on the simulated camera, one core: the whole-frame path and the windowed one.

Goals (issue 12): ≤ 0.1 ms per frame at 160×120 and ≤ 1 ms at 640×480, on real 640×480 renders
(focal length ×4, not an upscale), with the windowed detections identical to the whole frame's.
Frames come from a climb, a coast and a second climb of the simulated rig; each is timed right
after it is rendered, as the control loop sees it, the two paths taking turns to go first.
Reported: the fastest of REPEATS passes, in wall time and in this process's CPU time (the
machine is shared, so wall time includes other work).
"""

from __future__ import annotations

import time

from results import record  # a sibling script: run as python benchmarks/vision_speed.py
from sim_speed import pin_to_one_core  # a sibling script: run as python benchmarks/vision_speed.py

from app.rig.config import ActionsSection
from app.vision.detect import Detection, detect
from app.vision.thresholds import VisionThresholds
from app.vision.window import WindowedDetector
from hardware.sim.projection import DEFAULT_FOCAL_PX
from hardware.sim.rig import SimCameraSettings, build_sim_rig

PLAN = ["a1"] * 15 + ["a0"] * 10 + ["a1"] * 5
RESOLUTIONS = ((160, 120, 1), (640, 480, 4))
REPEATS = 5
THRESHOLDS = VisionThresholds()


def timed(detector, image) -> tuple[Detection, float, float]:
    wall, cpu = time.perf_counter(), time.process_time()
    detection = detector(image, THRESHOLDS)
    return detection, time.perf_counter() - wall, time.process_time() - cpu


def one_pass(camera: SimCameraSettings, seed: int) -> tuple[dict[str, list[float]], int, float]:
    """Totals of wall and CPU seconds per path over PLAN; mismatches; share of windowed frames."""
    rig = build_sim_rig(seed=seed, camera=camera)
    windowed = WindowedDetector()
    paths = {"whole": detect, "windowed": windowed.detect}
    totals = {name: [0.0, 0.0] for name in paths}
    actions = ActionsSection().build()
    targets = rig.servo.write((127, 127))
    mismatches = frames = 0
    for action in PLAN:
        for next_targets in actions[action].schedule(targets):
            image = rig.camera.read_latest().image
            order = ("whole", "windowed") if frames % 2 else ("windowed", "whole")
            found = {}
            for name in order:
                found[name], wall_s, cpu_s = timed(paths[name], image)
                totals[name][0] += wall_s
                totals[name][1] += cpu_s
            mismatches += found["whole"] != found["windowed"]
            frames += 1
            targets = rig.servo.write(next_targets)
            rig.advance(0.09)
    share = windowed.windowed_frames / frames
    per_frame = {name: [t / frames for t in pair] for name, pair in totals.items()}
    return per_frame, mismatches, share


def time_detectors(width: int, height: int, scale: int, seed: int = 3) -> dict:
    camera = SimCameraSettings(width, height, DEFAULT_FOCAL_PX * scale)
    passes = [one_pass(camera, seed) for _ in range(REPEATS)]
    best = {
        f"{name}_{kind}ms": 1000 * min(p[0][name][i] for p in passes)
        for name in ("whole", "windowed")
        for i, kind in enumerate(("", "cpu_"))
    }
    return {
        "width_px": width,
        "height_px": height,
        "frames": len(PLAN) * 8,
        **best,
        "windowed_share": passes[0][2],
        "mismatches": sum(p[1] for p in passes),
    }


def main() -> dict:
    pin_to_one_core()
    figures = {}
    for width, height, scale in RESOLUTIONS:
        r = time_detectors(width, height, scale)
        figures[f"vision_{width}x{height}"] = r
        print(
            f"vision {width}×{height}: windowed {r['windowed_ms']:.3f} ms per frame "
            f"(CPU {r['windowed_cpu_ms']:.3f}; {100 * r['windowed_share']:.0f} % of frames in a "
            f"window), whole frame {r['whole_ms']:.3f} ms (CPU {r['whole_cpu_ms']:.3f}); "
            f"{r['mismatches']} of {REPEATS * r['frames']} detections differ"
        )
    return figures


if __name__ == "__main__":
    record("vision_speed", main())
