"""The windowed detector gives exactly the whole frame's detections, and mostly from a window.

Frames come from the simulated rig climbing, coasting and climbing again at 160×120 and at a
real 640×480 render, plus frames made to defeat the window: the ball jumping across the view,
leaving it, hidden under the arm, and a second yellow object far from the ball.
"""

import numpy as np
import pytest

from app.rig.config import ActionsSection
from app.vision.detect import classify, detect
from app.vision.thresholds import VisionThresholds
from app.vision.window import WindowedDetector
from hardware.sim.projection import DEFAULT_FOCAL_PX
from hardware.sim.rig import SimCameraSettings, build_sim_rig

THRESHOLDS = VisionThresholds()
PLAN = ["a1"] * 10 + ["a0"] * 8 + ["a1"] * 3


def rig_frames(seed: int, scale: int) -> list[np.ndarray]:
    """Every frame of PLAN on a fresh rig, rendered at 160×120 times `scale`."""
    camera = SimCameraSettings(160 * scale, 120 * scale, DEFAULT_FOCAL_PX * scale)
    rig = build_sim_rig(seed=seed, camera=camera)
    actions = ActionsSection().build()
    targets = rig.servo.write((127, 127))
    frames = []
    for action in PLAN:
        for next_targets in actions[action].schedule(targets):
            frames.append(rig.camera.read_latest().image)
            targets = rig.servo.write(next_targets)
            rig.advance(0.09)
    return frames


def assert_same_as_whole_frame(frames: list[np.ndarray]) -> WindowedDetector:
    detector = WindowedDetector()
    for index, frame in enumerate(frames):
        assert detector.detect(frame, THRESHOLDS) == detect(frame, THRESHOLDS), index
    return detector


@pytest.mark.parametrize(("seed", "scale"), [(0, 1), (1, 1), (2, 1), (3, 1), (0, 4)])
def test_windowed_detections_equal_the_whole_frames_on_the_rigs_frames(seed, scale):
    detector = assert_same_as_whole_frame(rig_frames(seed, scale))
    assert detector.windowed_frames >= 0.85 * (detector.windowed_frames + detector.whole_frames)


def with_yellow_disc(frame: np.ndarray, centre: tuple[int, int], radius: int) -> np.ndarray:
    out = frame.copy()
    rows, cols = np.ogrid[: frame.shape[0], : frame.shape[1]]
    out[(rows - centre[1]) ** 2 + (cols - centre[0]) ** 2 <= radius**2] = (40, 230, 190)
    return out


def test_a_larger_yellow_object_outside_the_window_wins_as_in_the_whole_frame():
    frames = rig_frames(seed=4, scale=1)[:40]
    decoy = [with_yellow_disc(f, (8, 8), 12) for f in frames[20:30]]
    detector = assert_same_as_whole_frame(frames[:20] + decoy + frames[30:])
    assert detect(decoy[0], THRESHOLDS).ball_px[0] < 15  # the decoy, not the ball
    assert detector.whole_frames >= len(decoy)


def test_a_ball_that_jumps_leaves_or_hides_is_found_or_missed_as_in_the_whole_frame():
    frames = rig_frames(seed=5, scale=1)
    rest, orbit = frames[:4], frames[80:88]
    blank = rest[0].copy()
    blank[classify(blank, THRESHOLDS).ball > 0] = (60, 85, 112)  # the ball out of view
    # At rest the ball hangs under the patch and the links, partly hidden; then it jumps to the
    # orbit, vanishes and comes back elsewhere.
    sequence = rest + orbit[:3] + [blank, blank] + orbit[5:] + rest + [blank] + orbit
    assert not detect(blank, THRESHOLDS).ok
    assert_same_as_whole_frame(sequence)


def test_classification_is_the_max_of_red_and_green_rule_on_every_colour():
    """classify tests G (ball) or R (patch) for brightness; that is max(R, G) for each class.

    Every (G, R) pair, with blue at both sides of its threshold and at its extremes.
    """
    for thresholds in (THRESHOLDS, VisionThresholds(min_brightness=90, ball_margin=1)):
        blues = (0, thresholds.max_ball_blue, thresholds.max_ball_blue + 1, 255)
        b, g, r = np.meshgrid(blues, np.arange(256), np.arange(256), indexing="ij")
        colours = np.stack([b, g, r], axis=-1).astype(np.uint8).reshape(1024, 256, 3)
        masks = classify(colours, thresholds)
        b, g, r = (colours[..., i].astype(int) for i in range(3))
        bright = np.maximum(r, g) >= thresholds.min_brightness
        ball = (g - r >= thresholds.ball_margin) & (b <= thresholds.max_ball_blue) & bright
        patch = (r - g >= thresholds.patch_margin) & bright
        np.testing.assert_array_equal(masks.ball > 0, ball)
        np.testing.assert_array_equal(masks.patch > 0, patch)
