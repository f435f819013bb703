"""Detection of the ball and patch in one BGR frame, and their pixel distance H."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from app.vision.thresholds import VisionThresholds

Point = tuple[float, float]


@dataclass(frozen=True)
class Detection:
    """What one frame shows: centroids in px (x right, y down), H in px, and `ok` or why not."""

    ball_px: Point | None
    patch_px: Point | None
    h_px: float | None
    ok: bool
    reason: str | None = None


@dataclass(frozen=True)
class Masks:
    """Boolean-as-uint8 (0/255) masks of the pixels classified as ball and as patch."""

    ball: np.ndarray
    patch: np.ndarray


def classify(frame_bgr: np.ndarray, thresholds: VisionThresholds) -> Masks:
    """Classify every pixel of a BGR uint8 frame as ball, patch or neither."""
    if frame_bgr.ndim != 3 or frame_bgr.shape[2] != 3 or frame_bgr.dtype != np.uint8:
        raise ValueError(f"expected a BGR uint8 image (rows, cols, 3), got {frame_bgr.shape}")
    b, g, r = cv2.split(frame_bgr)
    r16 = r.astype(np.int16)
    g16 = g.astype(np.int16)
    bright = (r16 + g16) >= 2 * thresholds.min_brightness
    ball = bright & ((g16 - r16) >= thresholds.ball_margin) & (b <= thresholds.max_ball_blue)
    patch = bright & ((r16 - g16) >= thresholds.patch_margin)
    return Masks(ball=ball.view(np.uint8) * 255, patch=patch.view(np.uint8) * 255)


def largest_blob_centroid(mask: np.ndarray, min_blob_px: int) -> Point | None:
    """Centroid (x, y) of the largest 8-connected blob of a 0/255 mask, or None if too small."""
    count, _, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if count <= 1:
        return None
    areas = stats[1:, cv2.CC_STAT_AREA]
    best = int(np.argmax(areas))
    if areas[best] < min_blob_px:
        return None
    x, y = centroids[best + 1]
    return float(x), float(y)


def detect(frame_bgr: np.ndarray, thresholds: VisionThresholds) -> Detection:
    """Find the ball and patch; H is the Euclidean distance of their centroids."""
    masks = classify(frame_bgr, thresholds)
    ball = largest_blob_centroid(masks.ball, thresholds.min_blob_px)
    patch = largest_blob_centroid(masks.patch, thresholds.min_blob_px)
    missing = [name for name, point in (("ball", ball), ("patch", patch)) if point is None]
    if missing:
        return Detection(ball, patch, None, ok=False, reason=f"{' and '.join(missing)} not found")
    h = float(np.hypot(ball[0] - patch[0], ball[1] - patch[1]))
    return Detection(ball, patch, h, ok=True)
