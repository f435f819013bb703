"""Drawing what the vision found onto a frame: the ball, the patch and the H segment."""

from __future__ import annotations

import cv2
import numpy as np

from app.vision.detect import Detection

BALL_BGR = (0, 200, 255)
PATCH_BGR = (255, 0, 255)
H_BGR = (255, 255, 255)


def draw_detection(image: np.ndarray, detection: Detection | None) -> None:
    """Draw the ball, the patch and the H segment between them onto a BGR image in place."""
    if detection is None:
        return
    points = {"ball": detection.ball_px, "patch": detection.patch_px}
    for name, colour in (("ball", BALL_BGR), ("patch", PATCH_BGR)):
        if points[name] is not None:
            cv2.circle(image, _pixel(points[name]), 6, colour, 1, cv2.LINE_AA)
    if detection.ok:
        cv2.line(image, _pixel(points["ball"]), _pixel(points["patch"]), H_BGR, 1, cv2.LINE_AA)


def _pixel(point: tuple[float, float]) -> tuple[int, int]:
    return round(point[0]), round(point[1])
