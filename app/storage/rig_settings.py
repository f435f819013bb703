"""Rig settings saved from the API, per rig; on start they override the rig file's (vision
thresholds)."""

from __future__ import annotations

from sqlalchemy.orm import Session

from app.storage.models import RigSetting
from app.vision.thresholds import VisionThresholds

VISION_THRESHOLDS = "vision_thresholds"


def stored_thresholds(session: Session, rig: str) -> VisionThresholds | None:
    """The rig's vision thresholds saved by the colour calibration, or None if never saved."""
    row = session.get(RigSetting, (rig, VISION_THRESHOLDS))
    return None if row is None else VisionThresholds.model_validate(row.value)


def store_thresholds(session: Session, rig: str, thresholds: VisionThresholds) -> None:
    """Save (replace) the rig's vision thresholds; the caller commits."""
    session.merge(RigSetting(rig=rig, key=VISION_THRESHOLDS, value=thresholds.model_dump()))
