"""Per-revolution features from the camera's detections: H̄ first, then H's spread, the ball's
phase around the patch, the trend of H, and the action that drove the revolution."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from app.vision.detect import Detection

# The features a user names, each with the columns it contributes to a feature vector.
FEATURE_GROUPS: dict[str, tuple[str, ...]] = {
    "h_bar": ("h_bar",),
    "h_std": ("h_std",),
    "phase": ("phase_cos", "phase_sin"),
    "h_slope": ("h_slope",),
    "prev_action": ("prev_action",),
}
# Every column, in the order recorded with each transition (H̄ first).
FEATURE_NAMES = tuple(column for columns in FEATURE_GROUPS.values() for column in columns)
# The paper's state, and what runs recorded before the richer features (migration 0004).
PAPER_FEATURES = ("h_bar",)
LEGACY_FEATURE_NAMES = ("h_bar", "h_std")


class UnknownFeature(ValueError):
    """A feature name that is not one of FEATURE_GROUPS; `feature` is the name."""

    def __init__(self, feature: str) -> None:
        self.feature = feature
        super().__init__(f"unknown feature {feature!r}; known: {', '.join(FEATURE_GROUPS)}")


class MissingFeature(ValueError):
    """Recorded data that lacks a requested feature; `feature` is the name as requested."""

    def __init__(self, feature: str, where: str) -> None:
        self.feature = feature
        super().__init__(f"{where} did not record the feature {feature!r}")


def columns_of(feature: str) -> tuple[str, ...]:
    """The columns of one feature name (a feature, or one column of it); UnknownFeature else."""
    if feature in FEATURE_GROUPS:
        return FEATURE_GROUPS[feature]
    if feature in FEATURE_NAMES:
        return (feature,)
    raise UnknownFeature(feature)


def require_features(features: Iterable[str], recorded: Sequence[str], where: str) -> None:
    """Raise MissingFeature naming the first requested feature with a column not `recorded`."""
    for feature in features:
        if not set(columns_of(feature)) <= set(recorded):
            raise MissingFeature(feature, where)


def feature_columns(features: Iterable[str]) -> tuple[str, ...]:
    """The columns of the named features, H̄ first (the reward is H̄, so it is always a column).

    Raises UnknownFeature for a name that is neither a feature nor one of its columns.
    """
    columns = ["h_bar"]
    for name in features:
        columns += [column for column in columns_of(name) if column not in columns]
    return tuple(columns)


@dataclass(frozen=True)
class RevolutionFeatures:
    """Features of one revolution; invalid when too few of its frames had a detection.

    h_bar, h_std: mean and standard deviation of H over the valid frames (px).
    phase_cos, phase_sin: the direction of the ball from the patch at the last valid frame (image
        axes, x right, y down), a point on the unit circle since the phase is circular.
    h_slope: the least-squares slope of H against the frame number (px per frame).
    prev_action: the index of the action applied during this revolution — from the next
        decision's point of view, the action of the revolution before.
    """

    h_bar: float
    h_std: float
    valid_frames: int
    frames: int
    valid: bool
    phase_cos: float = math.nan
    phase_sin: float = math.nan
    h_slope: float = math.nan
    prev_action: float = math.nan

    def vector(self, names: Sequence[str] = PAPER_FEATURES) -> tuple[float, ...]:
        """The named feature columns, in order (see FEATURE_NAMES)."""
        return tuple(float(getattr(self, name)) for name in names)


NO_FEATURES = RevolutionFeatures(math.nan, math.nan, 0, 0, valid=False)


def min_valid_frames(frames: int) -> int:
    """Six of the paper's eight frames; the same three-quarters for other revolution lengths."""
    return max(1, math.ceil(0.75 * frames))


def revolution_features(detections: Sequence[Detection], action: int) -> RevolutionFeatures:
    """Summarise a revolution's detections (one per frame) under the action index it ran."""
    if len(detections) == 0:
        raise ValueError("a revolution needs at least one frame")
    found = [(i, d) for i, d in enumerate(detections) if d.ok and d.h_px is not None]
    n = len(found)
    valid = n >= min_valid_frames(len(detections))
    if n == 0:
        return RevolutionFeatures(
            math.nan, math.nan, 0, len(detections), valid, prev_action=float(action)
        )
    frame = np.array([i for i, _ in found], dtype=float)
    h = np.array([d.h_px for _, d in found], dtype=float)
    last = found[-1][1]
    dx, dy = last.ball_px[0] - last.patch_px[0], last.ball_px[1] - last.patch_px[1]
    radius = math.hypot(dx, dy)
    phase_cos, phase_sin = (dx / radius, dy / radius) if radius > 0 else (math.nan, math.nan)
    centred = frame - frame.mean()
    slope = float(centred @ (h - h.mean()) / (centred @ centred)) if n >= 2 else math.nan
    return RevolutionFeatures(
        h_bar=float(h.mean()),
        h_std=float(h.std()),
        valid_frames=n,
        frames=len(detections),
        valid=valid,
        phase_cos=phase_cos,
        phase_sin=phase_sin,
        h_slope=slope,
        prev_action=float(action),
    )
