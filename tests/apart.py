"""Running a coroutine on an event loop of its own, on a thread of its own: the main thread may
already run one (the browser tests' Playwright keeps one running for the whole session), and
asyncio.run refuses to start a second there."""

from __future__ import annotations

import asyncio
from collections.abc import Coroutine
from concurrent.futures import ThreadPoolExecutor
from typing import Any, TypeVar

T = TypeVar("T")


def run_apart(coroutine: Coroutine[Any, Any, T]) -> T:
    with ThreadPoolExecutor(max_workers=1) as thread:
        return thread.submit(asyncio.run, coroutine).result()
