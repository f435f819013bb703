"""Calibration view in a real Chromium: the thresholds and the mask show; saved changes apply."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import pytest
from playwright.sync_api import Page, expect

from tests.browser.conftest import Rest, screenshot

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

# The loop classifies the next frame with saved thresholds; the view polls the rig once a second.
DETECTION_TIMEOUT_MS = 20_000


@pytest.fixture
def thresholds(rest: Rest) -> Iterator[dict]:
    """The server's thresholds, put back afterwards whatever the test did (the server is shared)."""
    original = rest.get("/api/vision/thresholds")
    yield original
    status, payload = rest.call("PUT", "/api/vision/thresholds", original)
    assert status == 200, payload


def test_saved_thresholds_change_the_detection_and_restoring_them_brings_it_back(
    page: Page, rest: Rest, thresholds: dict, tmp_path: Path
) -> None:
    page.goto("/#/calibration")
    expect(page.get_by_test_id("nav-calibration")).to_have_class(re.compile(r"\bactive\b"))
    for name, value in thresholds.items():
        expect(page.get_by_test_id(f"slider-{name}")).to_have_value(str(value))
        expect(page.get_by_test_id(f"input-{name}")).to_have_value(str(value))
    status = page.get_by_test_id("save-status")
    expect(status).to_have_attribute("data-state", "current")
    mask, camera = page.get_by_test_id("mask"), page.get_by_test_id("camera")
    expect(mask).to_have_attribute("data-size", re.compile(r"^[1-9]\d*x[1-9]\d*$"))
    expect(camera).to_have_attribute("data-size", mask.get_attribute("data-size") or "")
    loads = int(mask.get_attribute("data-loads") or "0")
    expect(mask).not_to_have_attribute("data-loads", str(loads))  # it keeps refreshing
    detection = page.get_by_test_id("calibration-detection")
    expect(detection).to_have_attribute("data-ok", "true", timeout=DETECTION_TIMEOUT_MS)
    screenshot(page, tmp_path, "calibration-loaded")

    # Drag the brightness slider to its top: no pixel is bright enough, so nothing is found.
    slider = page.get_by_test_id("slider-min_brightness")
    slider.focus()
    slider.press("End")
    expect(page.get_by_test_id("input-min_brightness")).to_have_value("255")
    expect(status).to_have_attribute("data-state", "dirty")
    page.get_by_test_id("save-thresholds").click()
    expect(status).to_have_attribute("data-state", "saved")
    expect(status).to_have_text("saved")
    expect(page.get_by_test_id("error-message")).to_be_hidden()
    assert rest.get("/api/vision/thresholds") == thresholds | {"min_brightness": 255}
    expect(detection).to_have_attribute("data-ok", "false", timeout=DETECTION_TIMEOUT_MS)
    expect(detection).to_have_attribute("data-ball", "false")
    expect(detection).to_have_attribute("data-patch", "false")
    expect(page.get_by_test_id("detection-reason")).to_have_text("ball and patch not found")
    screenshot(page, tmp_path, "calibration-nothing-found")

    # A value the server refuses: its message shows in the banner and nothing changes.
    page.get_by_test_id("input-min_brightness").fill("300")
    expect(slider).to_have_value("255")
    page.get_by_test_id("save-thresholds").click()
    error = page.get_by_test_id("error-message")
    expect(error).to_be_visible()
    expect(error).to_contain_text("min_brightness")
    expect(error).to_contain_text("(422)")
    expect(status).to_have_attribute("data-state", "dirty")
    assert rest.get("/api/vision/thresholds")["min_brightness"] == 255

    # Reset to the loaded values and save: the ball and the patch are found again.
    page.get_by_test_id("reset-thresholds").click()
    for name, value in thresholds.items():
        expect(page.get_by_test_id(f"input-{name}")).to_have_value(str(value))
    expect(page.get_by_test_id("reset-thresholds")).to_be_disabled()
    page.get_by_test_id("save-thresholds").click()
    expect(status).to_have_attribute("data-state", "saved")
    expect(error).to_be_hidden()
    assert rest.get("/api/vision/thresholds") == thresholds
    expect(detection).to_have_attribute("data-ok", "true", timeout=DETECTION_TIMEOUT_MS)
    expect(detection).to_have_attribute("data-ball", "true")
    expect(detection).to_have_attribute("data-patch", "true")
    expect(page.get_by_test_id("detection-h")).to_have_text(re.compile(r"^\d+\.\d\d px$"))
