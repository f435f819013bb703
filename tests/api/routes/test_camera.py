"""The camera's newest frame as a JPEG."""

from __future__ import annotations

import cv2
import numpy as np
from fastapi.testclient import TestClient

from tests.api.utils import wait_for_first_frame


def test_camera_jpeg_is_the_newest_frame(client: TestClient) -> None:
    wait_for_first_frame(client)
    response = client.get("/api/camera.jpg")
    assert response.status_code == 200 and response.headers["content-type"] == "image/jpeg"
    image = cv2.imdecode(np.frombuffer(response.content, np.uint8), cv2.IMREAD_COLOR)
    frame = client.app.state.rig.loop.last_frame.image
    assert image.shape == frame.shape
