"""Per-revolution features computed from synthetic detections with known answers."""

import math

import numpy as np
import pytest

from app.vision.detect import Detection
from app.vision.features import (
    FEATURE_NAMES,
    UnknownFeature,
    feature_columns,
    revolution_features,
)

PATCH = (100.0, 80.0)


def seen(h_px: float, angle: float = 0.0) -> Detection:
    """The ball at distance h_px from the patch, in direction `angle` (image axes)."""
    ball = (PATCH[0] + h_px * math.cos(angle), PATCH[1] + h_px * math.sin(angle))
    return Detection(ball, PATCH, h_px, ok=True)


LOST = Detection(None, PATCH, None, ok=False, reason="ball not found")


def test_revolution_needs_six_of_eight_valid_frames():
    assert revolution_features([seen(10.0)] * 6 + [LOST] * 2, 0).valid
    five = revolution_features([seen(10.0)] * 5 + [LOST] * 3, 0)
    assert not five.valid and five.valid_frames == 5
    assert revolution_features([seen(1.0), seen(3.0)] * 4, 0).h_bar == pytest.approx(2.0)
    assert revolution_features([seen(1.0), seen(3.0)] * 4, 0).h_std == pytest.approx(1.0)


@pytest.mark.parametrize("angle", [0.0, 0.7, math.pi / 2, 2.5, -1.2, -math.pi / 2])
def test_phase_is_the_direction_of_the_ball_at_the_last_valid_frame(angle):
    frames = [seen(20.0, angle + 0.3 * k) for k in range(7)] + [seen(20.0, angle)]
    features = revolution_features([*frames, LOST], 1)
    assert features.phase_cos == pytest.approx(math.cos(angle))
    assert features.phase_sin == pytest.approx(math.sin(angle))


def test_slope_of_a_known_ramp_in_px_per_frame():
    ramp = [seen(10.0 + 1.5 * k, 0.2 * k) for k in range(8)]
    assert revolution_features(ramp, 0).h_slope == pytest.approx(1.5)
    # A lost frame leaves a gap in the frame numbers, not a shifted ramp.
    gapped = [*ramp[:3], LOST, *ramp[4:]]
    assert revolution_features(gapped, 0).h_slope == pytest.approx(1.5)
    falling = [seen(30.0 - 0.5 * k) for k in range(8)]
    assert revolution_features(falling, 0).h_slope == pytest.approx(-0.5)


def test_prev_action_is_the_action_of_the_revolution():
    assert revolution_features([seen(5.0)] * 8, 1).prev_action == 1.0
    assert revolution_features([seen(5.0)] * 8, 0).prev_action == 0.0
    assert revolution_features([LOST] * 8, 1).prev_action == 1.0


def test_feature_columns_expand_phase_and_put_h_bar_first():
    assert feature_columns(["phase"]) == ("h_bar", "phase_cos", "phase_sin")
    assert feature_columns(["h_slope", "h_bar"]) == ("h_bar", "h_slope")
    assert set(feature_columns(FEATURE_NAMES)) == set(FEATURE_NAMES)
    with pytest.raises(UnknownFeature) as raised:
        feature_columns(["h_bar", "speed"])
    assert raised.value.feature == "speed"


def test_vector_follows_the_names():
    features = revolution_features([seen(10.0 + k, 0.0) for k in range(8)], 1)
    vector = np.array(features.vector(FEATURE_NAMES))
    assert vector.shape == (len(FEATURE_NAMES),)
    assert dict(zip(FEATURE_NAMES, vector, strict=True)) == pytest.approx(
        {
            "h_bar": 13.5,
            "h_std": np.std(np.arange(8.0)),
            "phase_cos": 1.0,
            "phase_sin": 0.0,
            "h_slope": 1.0,
            "prev_action": 1.0,
        }
    )
