"""Colour calibration: a camera frame with the pixels the vision thresholds classify as ball and
patch painted, and the detection drawn, as PNG."""

from __future__ import annotations

import cv2

from app.vision.annotate import draw_detection
from app.vision.detect import classify, detect
from app.vision.thresholds import VisionThresholds
from hardware.interfaces import Frame

BALL_MASK_BGR = (255, 255, 0)
PATCH_MASK_BGR = (255, 0, 255)


def mask_png(frame: Frame, thresholds: VisionThresholds) -> bytes:
    """The frame with ball pixels cyan and patch pixels magenta, and the detection drawn."""
    masks = classify(frame.image, thresholds)
    image = frame.image.copy()
    image[masks.ball > 0] = BALL_MASK_BGR
    image[masks.patch > 0] = PATCH_MASK_BGR
    draw_detection(image, detect(frame.image, thresholds))
    ok, encoded = cv2.imencode(".png", image)
    if not ok:
        raise RuntimeError("PNG encoding failed")
    return encoded.tobytes()
