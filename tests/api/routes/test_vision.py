"""Colour calibration: thresholds read, set, refused, applied at once and kept; the mask image."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.main import create_app
from app.service.rig_service import RigService
from app.vision.annotate import draw_detection
from app.vision.detect import classify, detect
from app.vision.thresholds import VisionThresholds
from tests.api.utils import error_fields, operator_client
from tests.waiting import wait_until

DEFAULTS = {
    "min_brightness": 160,
    "ball_margin": 12,
    "max_ball_blue": 140,
    "patch_margin": 60,
    "min_blob_px": 4,
}
BLIND = DEFAULTS | {"min_brightness": 255}
CYAN_BGR, MAGENTA_BGR = (255, 255, 0), (255, 0, 255)


def next_detection(client: TestClient) -> dict:
    """The detection of a frame read wholly after now (the tick in flight may predate it)."""
    ticks = client.get("/api/rig").json()["stats"]["ticks"]
    rig = wait_until(
        lambda: client.get("/api/rig").json(),
        lambda rig: rig["stats"]["ticks"] >= ticks + 2,
        "the loop to tick",
        interval_s=0.01,
    )
    return rig["last_detection"]


def painted(image: np.ndarray, bgr: tuple[int, int, int]) -> np.ndarray:
    return np.all(image == np.array(bgr, np.uint8), axis=2)


def read_mask(client: TestClient) -> np.ndarray:
    response = client.get("/api/vision/mask.png")
    assert response.status_code == 200 and response.headers["content-type"] == "image/png"
    return cv2.imdecode(np.frombuffer(response.content, np.uint8), cv2.IMREAD_COLOR)


def expected_mask(frame: np.ndarray, thresholds: VisionThresholds) -> tuple[np.ndarray, np.ndarray]:
    """The frame with ball pixels cyan and patch pixels magenta; where the detection is drawn."""
    masks = classify(frame, thresholds)
    expected = frame.copy()
    expected[masks.ball > 0] = CYAN_BGR
    expected[masks.patch > 0] = MAGENTA_BGR
    overlay = np.zeros_like(frame)
    draw_detection(overlay, detect(frame, thresholds))
    return expected, overlay.any(axis=2)


def test_thresholds_are_the_loops(client: TestClient, rig: RigService) -> None:
    assert client.get("/api/vision/thresholds").json() == DEFAULTS
    assert rig.loop.thresholds.model_dump() == DEFAULTS


def test_new_thresholds_apply_from_the_next_frame(client: TestClient) -> None:
    assert next_detection(client)["ok"]
    response = client.put("/api/vision/thresholds", json=BLIND)
    assert response.status_code == 200 and response.json() == BLIND
    assert client.get("/api/vision/thresholds").json() == BLIND
    blind = next_detection(client)
    assert not blind["ok"] and blind["reason"] == "ball and patch not found"
    client.put("/api/vision/thresholds", json=DEFAULTS)
    assert next_detection(client)["ok"]


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"min_brightness": 256}, "min_brightness"),
        ({"ball_margin": 0}, "ball_margin"),
        ({"max_ball_blue": -1}, "max_ball_blue"),
        ({"patch_margin": "wide"}, "patch_margin"),
        ({"min_blob_px": 2.5}, "min_blob_px"),
    ],
)
def test_bad_values_are_refused_naming_the_field(
    client: TestClient, rig: RigService, change: dict, field: str
) -> None:
    response = client.put("/api/vision/thresholds", json=DEFAULTS | change)
    assert response.status_code == 422 and error_fields(response) == [field]
    assert rig.loop.thresholds.model_dump() == DEFAULTS


def test_every_field_is_required(client: TestClient) -> None:
    partial = {k: v for k, v in BLIND.items() if k != "patch_margin"}
    response = client.put("/api/vision/thresholds", json=partial)
    assert response.status_code == 422 and error_fields(response) == ["patch_margin"]
    assert client.get("/api/vision/thresholds").json() == DEFAULTS


def test_stored_thresholds_override_the_rig_file_after_a_restart(
    settings: Settings, tmp_path: Path
) -> None:
    rig_file = tmp_path / "rig.toml"
    rig_file.write_text('kind = "sim"\n\n[vision]\nmin_brightness = 150\nmin_blob_px = 6\n')
    from_file = settings.model_copy(update={"rig": str(rig_file)})
    with operator_client(create_app(from_file)) as client:
        assert client.get("/api/vision/thresholds").json()["min_brightness"] == 150
        assert client.put("/api/vision/thresholds", json=BLIND).status_code == 200
    with operator_client(create_app(from_file)) as client:
        assert client.get("/api/vision/thresholds").json() == BLIND
        assert client.app.state.rig.loop.thresholds.model_dump() == BLIND
        assert not next_detection(client)["ok"]


def test_mask_is_the_newest_frame_classified_by_the_current_thresholds(
    client: TestClient, rig: RigService
) -> None:
    rig.loop.close()  # hold the newest frame still
    frame = rig.loop.last_frame.image
    for body in (DEFAULTS, BLIND):
        client.put("/api/vision/thresholds", json=body)
        expected, drawn = expected_mask(frame, VisionThresholds(**body))
        image = read_mask(client)
        assert image.shape == frame.shape
        assert np.array_equal(image[~drawn], expected[~drawn])
    assert painted(expected_mask(frame, VisionThresholds())[0], CYAN_BGR).sum() > 20


def test_mask_before_the_first_frame_is_503(client: TestClient, rig: RigService) -> None:
    rig.loop.close()
    rig.loop.last_frame = None
    assert client.get("/api/vision/mask.png").status_code == 503
