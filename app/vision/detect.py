"""Detection of the ball and patch in one BGR frame, and their pixel distance H."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np

from app.vision.thresholds import VisionThresholds

Point = tuple[float, float]
Box = tuple[int, int, int, int]  # x, y, width, height in px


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


class Blob(NamedTuple):
    """The largest blob of a mask: its pixel count, centroid and bounding box (a tuple: one is
    made per class per frame)."""

    area_px: float
    centroid_px: Point
    box: Box


def classify(frame_bgr: np.ndarray, thresholds: VisionThresholds) -> Masks:
    """Classify every pixel of a BGR uint8 frame as ball, patch or neither.

    A ball pixel has G − R ≥ a margin ≥ 1, so its max(R, G) is G; a patch pixel's is R. The
    brightness test is therefore one comparison per class, with the same result; the ball's two
    bounds on single channels (B, G) are one range test of the frame.
    """
    if frame_bgr.ndim != 3 or frame_bgr.shape[2] != 3 or frame_bgr.dtype != np.uint8:
        raise ValueError(f"expected a BGR uint8 image (rows, cols, 3), got {frame_bgr.shape}")
    t = thresholds
    _, g, r = cv2.split(frame_bgr)
    ball = cv2.compare(cv2.subtract(g, r), t.ball_margin, cv2.CMP_GE)
    ball &= cv2.inRange(frame_bgr, (0, t.min_brightness, 0), (t.max_ball_blue, 255, 255))
    patch = cv2.compare(cv2.subtract(r, g), t.patch_margin, cv2.CMP_GE)
    patch &= cv2.compare(r, t.min_brightness, cv2.CMP_GE)
    return Masks(ball=ball, patch=patch)


def largest_blob(
    mask: np.ndarray, min_blob_px: int, offset: tuple[int, int] = (0, 0)
) -> Blob | None:
    """The largest 8-connected blob of a 0/255 mask, or None if too small; `offset` is added
    to its position (the mask's origin in the frame).

    Each external contour outlines one 8-connected blob; its pixels are counted within the
    blob's bounding box (mask ∧ filled contour), which is far cheaper than labelling the frame.
    Blobs are tried largest box first, so the search stops at the first box smaller than the
    best count; of blobs with equal counts the one with the larger box wins.
    """
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    boxes = [cv2.boundingRect(contour) for contour in contours]
    order = range(len(boxes))  # one box, the usual case: nothing to sort
    if len(boxes) > 1:
        order = sorted(order, key=lambda i: -boxes[i][2] * boxes[i][3])
    best: Blob | None = None
    for i in order:
        x, y, w, h = boxes[i]
        if w * h < min_blob_px or (best is not None and w * h <= best.area_px):
            break
        blob = mask[y : y + h, x : x + w]
        if len(boxes) > 1 and any(_overlap(boxes[i], b) for j, b in enumerate(boxes) if j != i):
            blob = np.zeros((h, w), np.uint8)  # keep only this blob's pixels in its box
            cv2.drawContours(blob, contours, i, 255, thickness=cv2.FILLED, offset=(-x, -y))
            blob &= mask[y : y + h, x : x + w]
        m = cv2.moments(blob, binaryImage=True)
        if m["m00"] >= min_blob_px and (best is None or m["m00"] > best.area_px):
            x, y = x + offset[0], y + offset[1]
            centroid = (x + m["m10"] / m["m00"], y + m["m01"] / m["m00"])
            best = Blob(m["m00"], centroid, (x, y, w, h))
    return best


def _overlap(a: Box, b: Box) -> bool:
    return a[0] < b[0] + b[2] and b[0] < a[0] + a[2] and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]


def detection_of(ball: Blob | None, patch: Blob | None) -> Detection:
    """The detection the two blobs make; H is the Euclidean distance of their centroids."""
    ball_px = None if ball is None else ball.centroid_px
    patch_px = None if patch is None else patch.centroid_px
    missing = [name for name, point in (("ball", ball_px), ("patch", patch_px)) if point is None]
    if missing:
        reason = f"{' and '.join(missing)} not found"
        return Detection(ball_px, patch_px, None, ok=False, reason=reason)
    h = math.hypot(ball_px[0] - patch_px[0], ball_px[1] - patch_px[1])
    return Detection(ball_px, patch_px, h, ok=True)


def find_blobs(
    frame_bgr: np.ndarray, thresholds: VisionThresholds, offset: tuple[int, int] = (0, 0)
) -> tuple[Blob | None, Blob | None]:
    """The ball's and the patch's largest blobs in a frame (or a window of one at `offset`)."""
    masks = classify(frame_bgr, thresholds)
    return (
        largest_blob(masks.ball, thresholds.min_blob_px, offset),
        largest_blob(masks.patch, thresholds.min_blob_px, offset),
    )


def detect(frame_bgr: np.ndarray, thresholds: VisionThresholds) -> Detection:
    """Find the ball and patch in the whole frame; H is the distance of their centroids."""
    return detection_of(*find_blobs(frame_bgr, thresholds))
