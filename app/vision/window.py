"""Detection in a window around where the blobs are going, with exactly the whole frame's answer.

Both the ball and the patch need max(R, G) ≥ `min_brightness`. When no byte of the frame outside
the window reaches it, every pixel the whole-frame path could classify lies inside the window, and
a dark ring (or the frame's edge) bounds it, so the window's contours, blobs and centroids are the
whole frame's, shifted. Checking that takes a max over the bands around the window, far cheaper
than classifying them. Otherwise, and while nothing is known yet, it detects in the whole frame.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from app.vision.detect import Blob, Box, Detection, detection_of, find_blobs
from app.vision.thresholds import VisionThresholds

Window = tuple[int, int, int, int]  # x0, y0, x1, y1 (exclusive) in px
Blobs = tuple[Blob | None, Blob | None]  # ball, patch


class WindowedDetector:
    """`detect` for a stream of frames, searching each where the last two frames say to look.

    The patch is expected to move on as it just moved, and the ball to keep circling it: its
    offset from the patch turns and stretches as it just did. The window holds both predicted
    boxes, widened by `margin` times the larger box side. One detector serves one camera.
    """

    def __init__(self, margin: float = 0.6) -> None:
        self.margin = margin
        self.windowed_frames = 0
        self.whole_frames = 0
        self._last: Blobs = (None, None)
        self._previous: Blobs = (None, None)

    def detect(self, frame_bgr: np.ndarray, thresholds: VisionThresholds) -> Detection:
        """What `app.vision.detect.detect` finds in the frame."""
        height, width = frame_bgr.shape[:2]
        window = self._window(width, height)
        if window is not None and _dark_outside(frame_bgr, window, thresholds.min_brightness):
            x0, y0, x1, y1 = window
            # OpenCV splits a contiguous copy several times faster than a strided view.
            crop = np.ascontiguousarray(frame_bgr[y0:y1, x0:x1])
            blobs = find_blobs(crop, thresholds, offset=(x0, y0))
            self.windowed_frames += 1
        else:
            blobs = find_blobs(frame_bgr, thresholds)
            self.whole_frames += 1
        self._previous, self._last = self._last, blobs
        return detection_of(*blobs)

    def _window(self, width: int, height: int) -> Window | None:
        boxes = _predicted_boxes(self._last, self._previous)
        if not boxes:
            return None
        x0, y0, w, h = boxes[0]
        x1, y1, side = x0 + w, y0 + h, max(w, h)
        for x, y, w, h in boxes[1:]:
            x0, y0, x1, y1, side = (
                min(x0, x),
                min(y0, y),
                max(x1, x + w),
                max(y1, y + h),
                max(side, w, h),
            )
        pad = max(2, round(self.margin * side))
        x0, y0 = max(0, x0 - pad), max(0, y0 - pad)
        x1, y1 = min(width, x1 + pad), min(height, y1 + pad)
        return (x0, y0, x1, y1) if x0 < x1 and y0 < y1 else None


def _predicted_boxes(last: Blobs, previous: Blobs) -> list[Box]:
    """Boxes of the last blobs moved to where they are expected in the next frame."""
    (ball, patch), (ball_before, patch_before) = last, previous
    boxes = []
    if patch is not None:
        px, py = patch.centroid_px
        if patch_before is not None:
            px, py = 2 * px - patch_before.centroid_px[0], 2 * py - patch_before.centroid_px[1]
        boxes.append(_moved(patch, px, py))
    if ball is not None:
        bx, by = ball.centroid_px
        if None not in (ball_before, patch, patch_before):
            rx, ry = bx - patch.centroid_px[0], by - patch.centroid_px[1]
            qx = ball_before.centroid_px[0] - patch_before.centroid_px[0]
            qy = ball_before.centroid_px[1] - patch_before.centroid_px[1]
            turn = math.atan2(qx * ry - qy * rx, qx * rx + qy * ry)
            stretch = min(max(math.hypot(rx, ry) / max(math.hypot(qx, qy), 1e-6), 0.5), 2.0)
            c, s = stretch * math.cos(turn), stretch * math.sin(turn)
            bx, by = px + c * rx - s * ry, py + s * rx + c * ry
        elif ball_before is not None:
            bx, by = 2 * bx - ball_before.centroid_px[0], 2 * by - ball_before.centroid_px[1]
        boxes.append(_moved(ball, bx, by))
    return boxes


def _moved(blob: Blob, x: float, y: float) -> Box:
    bx, by, w, h = blob.box
    return bx + round(x - blob.centroid_px[0]), by + round(y - blob.centroid_px[1]), w, h


def _dark_outside(frame_bgr: np.ndarray, window: Window, level: int) -> bool:
    """Whether every byte outside the window, and on its border inside the frame, is < level.

    The border counts as outside so that a dark ring bounds the window wherever it does not run
    along the frame's edge. Blue is tested too, which only makes the test stricter.
    """
    height, width = frame_bgr.shape[:2]
    x0, y0, x1, y1 = window
    x0, y0 = x0 + (x0 > 0), y0 + (y0 > 0)
    x1, y1 = x1 - (x1 < width), y1 - (y1 < height)
    rows = frame_bgr.reshape(height, -1)  # B, G, R interleaved: column x is bytes 3x … 3x + 2
    for band in (rows[:y0], rows[y1:], rows[y0:y1, : 3 * x0], rows[y0:y1, 3 * x1 :]):
        if band.size and cv2.minMaxLoc(band)[1] >= level:
            return False
    return True
