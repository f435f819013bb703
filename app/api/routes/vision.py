"""Colour calibration: read and set the vision thresholds, and see the pixels they classify."""

from __future__ import annotations

from fastapi import APIRouter, Response

from app.api.deps import NewestFrameDep, RigDep, SessionDep
from app.api.errors import errors
from app.api.schemas import VisionThresholdsIn
from app.service import calibration
from app.vision.thresholds import VisionThresholds

router = APIRouter(prefix="/vision", tags=["vision"])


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
    return Response(calibration.mask_png(frame, rig.thresholds), media_type="image/png")
