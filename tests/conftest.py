"""Fixtures for more than one test directory: Debian's Chromium, one Playwright for the session
(the browser tests and the wheel's test share it: two sync Playwrights cannot run at once), and
videos only for the tests that watch them."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from playwright.sync_api import Browser, sync_playwright

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]


@pytest.fixture(autouse=True)
def _videos_only_where_a_test_watches_them(
    request: pytest.FixtureRequest,
    monkeypatch: pytest.MonkeyPatch,
    tmp_path_factory: pytest.TempPathFactory,
) -> None:
    """A test's server keeps videos only if the test is marked `video`, and then in a directory
    of its own, never in the user's data directory (a test on PostgreSQL has no SQLite file to
    keep them beside). As shipped, the encoder runs only on CPU time nothing else wants: on
    cores kept busy it gets none, every other server's stop would wait out its bound for videos
    no test reads, and a video test would wait for ever; so theirs runs niced instead."""
    if request.node.get_closest_marker("video") is None:
        monkeypatch.setenv("GYRE_VIDEO", "off")
    else:
        monkeypatch.setenv("GYRE_VIDEO_ENCODER", "nice")
    monkeypatch.setenv("GYRE_VIDEO_DIR", str(tmp_path_factory.mktemp("videos")))


@pytest.fixture(scope="session")
def browser() -> Iterator[Browser]:
    """Debian's Chromium driven by Playwright; never a downloaded browser."""
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: install it with .ci/chromium.sh (Debian's chromium)")
    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield chromium
        chromium.close()
