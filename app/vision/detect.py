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
    bright = cv2.compare(cv2.max(r, g), thresholds.min_brightness, cv2.CMP_GE)
    ball = cv2.compare(cv2.subtract(g, r), thresholds.ball_margin, cv2.CMP_GE)
    ball &= cv2.compare(b, thresholds.max_ball_blue, cv2.CMP_LE)
    ball &= bright
    patch = cv2.compare(cv2.subtract(r, g), thresholds.patch_margin, cv2.CMP_GE)
    patch &= bright
    return Masks(ball=ball, patch=patch)


def largest_blob_centroid(mask: np.ndarray, min_blob_px: int) -> Point | None:
    """Centroid (x, y) of the largest 8-connected blob of a 0/255 mask, or None if too small.

    Each external contour outlines one 8-connected blob; its pixels are counted within the
    blob's bounding box (mask ∧ filled contour), which is far cheaper than labelling the frame.
    """
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    best: tuple[float, float, float] | None = None
    for contour in contours:
        x, y, w, h = cv2.boundingRect(contour)
        if w * h < min_blob_px or (best is not None and w * h <= best[0]):
            continue
        blob = mask[y : y + h, x : x + w]
        if len(contours) > 1:  # other blobs may reach into this one's bounding box
            blob = np.zeros((h, w), np.uint8)
            cv2.drawContours(blob, [contour], -1, 255, thickness=cv2.FILLED, offset=(-x, -y))
            blob &= mask[y : y + h, x : x + w]
        m = cv2.moments(blob, binaryImage=True)
        if m["m00"] >= min_blob_px and (best is None or m["m00"] > best[0]):
            best = (m["m00"], x + m["m10"] / m["m00"], y + m["m01"] / m["m00"])
    return None if best is None else (best[1], best[2])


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
