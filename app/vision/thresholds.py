"""Colour thresholds that separate the yellow ball and the pink patch from the background."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class VisionThresholds(BaseModel):
    """Per-pixel classification, as the paper separates the blobs (section 2).

    A pixel is *bright* when max(R, G) ≥ `min_brightness`. A bright pixel is ball when
    G − R ≥ `ball_margin` and B ≤ `max_ball_blue`, patch when R − G ≥ `patch_margin`.
    Blobs smaller than `min_blob_px` pixels are ignored as noise.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")  # a misspelt key is no default

    min_brightness: int = Field(160, ge=0, le=255)
    ball_margin: int = Field(12, ge=1, le=255)
    max_ball_blue: int = Field(140, ge=0, le=255)
    patch_margin: int = Field(60, ge=1, le=255)
    min_blob_px: int = Field(4, ge=1, le=100_000)
