"""The camera feed: one JPEG encoding per frame, shared by every viewer."""

from __future__ import annotations

import asyncio

import cv2
import numpy as np

from app.rig.simulate import sim_session
from app.service.camera_feed import CameraFeed
from tests.apart import run_apart


def decode(jpeg: bytes) -> np.ndarray:
    return cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)


def test_each_frame_is_encoded_once_for_all_viewers_and_again_for_a_new_frame():
    loop = sim_session(seed=0).loop
    feed = CameraFeed(loop)

    async def viewers(n: int) -> list[tuple[int, bytes]]:
        return await asyncio.gather(*(feed.newest() for _ in range(n)))

    first = run_apart(viewers(10))
    assert {index for index, _ in first} == {loop.last_frame.index}
    assert len({jpeg for _, jpeg in first}) == 1 and feed.encoded == 1
    assert decode(first[0][1]).shape == loop.last_frame.image.shape

    loop.tick()
    second = run_apart(viewers(3))
    assert feed.encoded == 2
    assert {index for index, _ in second} == {loop.last_frame.index} != {first[0][0]}


def test_a_viewer_that_leaves_does_not_cancel_the_encoding_of_the_others():
    loop = sim_session(seed=0).loop
    feed = CameraFeed(loop)

    async def leave_early_then_ask() -> tuple[int, bytes]:
        leaving = asyncio.ensure_future(feed.newest())
        await asyncio.sleep(0)
        leaving.cancel()
        return await feed.newest()

    index, jpeg = run_apart(leave_early_then_ask())
    assert index == loop.last_frame.index and decode(jpeg) is not None and feed.encoded == 1
