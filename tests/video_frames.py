"""Checking a run's video against its rows: its frames decoded, each seen again, and the frames
whose detection is a coin toss under any change of a pixel (a ball or patch cut in two halves)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from fastapi.testclient import TestClient

from app.storage.video import read_video
from app.vision.detect import classify
from app.vision.thresholds import VisionThresholds
from tests.waiting import wait_until

# Of two blobs of one colour this close in size, which is the largest is the codec's to decide.
TIE_RATIO = 0.9
# The codec's loss on a frame that is no tie: its H moves at most this far (app/storage/video.py).
H_LOSS_PX = 0.5


def all_items(client: TestClient, path: str, limit: int = 5000) -> list[dict]:
    """Every item of a paged list."""
    items: list[dict] = []
    while True:
        page = client.get(path, params={"offset": len(items), "limit": limit}).json()
        items += page["items"]
        if len(items) >= page["total"]:
            return items


def finished_video(client: TestClient, run_id: int) -> dict:
    """The run once its video is written (the encoder may finish after the run's end)."""
    return wait_until(
        lambda: client.get(f"/api/runs/{run_id}").json(),
        lambda run: run["video"] is not None and run["video"]["status"] != "recording",
        f"run {run_id}'s video to be written",
    )


def downloaded_frames(client: TestClient, run_id: int, tmp_path: Path) -> dict[int, np.ndarray]:
    """The run's video as GET /api/runs/{id}/video serves it: image by pts."""
    response = client.get(f"/api/runs/{run_id}/video")
    assert response.status_code == 200, response.text
    path = tmp_path / f"run-{run_id}.mp4"
    path.write_bytes(response.content)
    period_s = client.get(f"/api/runs/{run_id}").json()["video"]["frame_period_s"]
    return dict(read_video(path, period_s))


def is_tie(image: np.ndarray, thresholds: VisionThresholds) -> bool:
    """Whether the ball's or the patch's two largest blobs are within TIE_RATIO in size."""
    masks = classify(image, thresholds)
    for mask in (masks.ball, masks.patch):
        _, _, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        areas = sorted(stats[1:, cv2.CC_STAT_AREA], reverse=True)
        if len(areas) >= 2 and areas[1] >= max(thresholds.min_blob_px, TIE_RATIO * areas[0]):
            return True
    return False
