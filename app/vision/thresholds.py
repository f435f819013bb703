"""Colour thresholds that separate the yellow ball and the pink patch from the background."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator


class VisionThresholds(BaseModel):
    """Per-pixel classification, as the paper separates the blobs (section 2).

    A pixel is *bright* when (R + G) / 2 ≥ `min_brightness`. A bright pixel is ball when
    G − R ≥ `ball_margin` and B ≤ `max_ball_blue`, patch when R − G ≥ `patch_margin`.
    Blobs smaller than `min_blob_px` pixels are ignored as noise.
    """

    model_config = ConfigDict(frozen=True)

    min_brightness: int = Field(150, ge=0, le=255)
    ball_margin: int = Field(12, ge=1, le=255)
    max_ball_blue: int = Field(140, ge=0, le=255)
    patch_margin: int = Field(60, ge=1, le=255)
    min_blob_px: int = Field(4, ge=1, le=100_000)

    @model_validator(mode="after")
    def _margins_make_sense(self) -> VisionThresholds:
        if self.min_brightness + self.ball_margin > 510:
            raise ValueError("min_brightness + ball_margin cannot exceed 510")
        return self
