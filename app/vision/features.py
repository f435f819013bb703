"""Per-revolution features: H̄ (mean H over the revolution's valid frames) first, then std of H."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

FEATURE_NAMES = ("h_bar", "h_std")


@dataclass(frozen=True)
class RevolutionFeatures:
    """Features of one revolution; invalid when too few of its frames had a detection."""

    h_bar: float
    h_std: float
    valid_frames: int
    frames: int
    valid: bool

    def vector(self, names: Sequence[str] = ("h_bar",)) -> tuple[float, ...]:
        """The feature vector used for state grounding, H̄ first."""
        return tuple(float(getattr(self, name)) for name in names)


def min_valid_frames(frames: int) -> int:
    """Six of the paper's eight frames; the same three-quarters for other revolution lengths."""
    return max(1, int(np.ceil(0.75 * frames)))


def revolution_features(h_px: Sequence[float | None]) -> RevolutionFeatures:
    """Summarise the H of a revolution's frames (None where the detection failed)."""
    if len(h_px) == 0:
        raise ValueError("a revolution needs at least one frame")
    values = np.array([h for h in h_px if h is not None], dtype=float)
    valid = len(values) >= min_valid_frames(len(h_px))
    h_bar = float(values.mean()) if len(values) else float("nan")
    h_std = float(values.std()) if len(values) else float("nan")
    return RevolutionFeatures(h_bar, h_std, len(values), len(h_px), valid)
