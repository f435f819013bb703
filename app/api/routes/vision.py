"""Colour calibration: read and set the vision thresholds, and see the pixels they classify."""

from __future__ import annotations

import cv2
from fastapi import APIRouter, Response

from app.api.deps import NewestFrameDep, RigDep, SessionDep
from app.api.errors import errors
from app.api.schemas import VisionThresholdsIn
from app.vision.annotate import draw_detection
from app.vision.detect import classify, detect
from app.vision.thresholds import VisionThresholds

router = APIRouter(prefix="/vision", tags=["vision"])
BALL_MASK_BGR = (255, 255, 0)
PATCH_MASK_BGR = (255, 0, 255)


@router.get("/thresholds")
def read_thresholds(rig: RigDep) -> VisionThresholds:
    return rig.thresholds


@router.put("/thresholds")
def set_thresholds(body: VisionThresholdsIn, session: SessionDep, rig: RigDep) -> VisionThresholds:
    """Store the thresholds and apply them: the loop's next frame is classified with them."""
    rig.set_thresholds(session, body)
    return body


@router.get(
    "/mask.png",
    response_class=Response,
    responses={200: {"content": {"image/png": {}}, "description": "a PNG"}, **errors(503)},
)
def mask_png(frame: NewestFrameDep, rig: RigDep) -> Response:
    """The newest frame with ball and patch pixels painted, classified by the current thresholds."""
    thresholds = rig.thresholds
    masks = classify(frame.image, thresholds)
    image = frame.image.copy()
    image[masks.ball > 0] = BALL_MASK_BGR
    image[masks.patch > 0] = PATCH_MASK_BGR
    draw_detection(image, detect(frame.image, thresholds))
    ok, encoded = cv2.imencode(".png", image)
    if not ok:
        raise RuntimeError("PNG encoding failed")
    return Response(encoded.tobytes(), media_type="image/png")
