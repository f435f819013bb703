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


def test_camera_jpeg_and_the_mjpeg_stream_share_one_encoding_per_frame(client: TestClient) -> None:
    wait_for_first_frame(client)
    feed = client.app.state.camera_feed
    with client.stream("GET", "/api/camera.mjpg") as stream:
        assert stream.headers["content-type"].startswith("multipart/x-mixed-replace")
        head = b""
        for chunk in stream.iter_bytes():
            head += chunk
            if b"\r\n\r\n" in head:
                break
    assert head.startswith(b"--frame\r\nContent-Type: image/jpeg")
    encoded = feed.encoded
    client.app.state.rig.loop.close()  # no new frames: both requests below see the same one
    first = client.get("/api/camera.jpg").content
    assert client.get("/api/camera.jpg").content == first
    assert feed.encoded <= encoded + 1
