"""The UI on a phone at the rig (390 × 844): no view scrolls sideways, the header wraps, and the
e-stop is on screen without scrolling, for the operator and the viewer."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

import pytest
from playwright.sync_api import Browser, Page, expect
from playwright.sync_api import TimeoutError as PlaywrightTimeoutError

from tests.api.utils import OPERATOR_TOKEN, VIEWER_TOKEN
from tests.browser.conftest import screenshot, sign_in

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

PHONE = {"width": 390, "height": 844}
TOKENS = {"operator": OPERATOR_TOKEN, "viewer": VIEWER_TOKEN}


@pytest.fixture(params=["operator", "viewer"])
def phone(request: pytest.FixtureRequest, browser: Browser, base_url: str) -> Iterator[Page]:
    context = browser.new_context(base_url=base_url, viewport=PHONE)
    sign_in(context, TOKENS[request.param])
    page = context.new_page()
    page_errors: list[str] = []
    page.on("pageerror", lambda error: page_errors.append(str(error)))
    yield page
    context.close()
    assert not page_errors, f"uncaught errors in the page: {page_errors}"


def overflow(page: Page) -> dict:
    """How far the page and each header item reach past the viewport's width."""
    return page.evaluate(
        """() => ({
          scrollWidth: document.documentElement.scrollWidth,
          innerWidth: window.innerWidth,
          header: [...document.querySelectorAll('header > *')]
            .filter((e) => e.offsetParent !== null)
            .map((e) => [e.dataset.testid || e.tagName, Math.ceil(e.getBoundingClientRect().right)])
            .filter(([, right]) => right > window.innerWidth),
        })"""
    )


def fits_the_screen(page: Page) -> None:
    """Waits (a loaded machine may take a while) for the charts to take the width they are given;
    a view that never fits fails the assertions after it."""
    with contextlib.suppress(PlaywrightTimeoutError):
        page.wait_for_function(
            "document.documentElement.scrollWidth <= window.innerWidth", timeout=10_000
        )


def test_every_view_fits_a_phone_and_the_estop_is_on_screen(
    phone: Page, explored_run: int, fitted_model: dict, tmp_path: Path
) -> None:
    page = phone
    views = {
        "live": "current-run",
        "data": f"run-check-{explored_run}",
        "models": f"open-model-{fitted_model['id']}",
        "policies": "fig3-plot",
        "experiment": "experiments-table",
        "calibration": "save-status",
        f"runs/{explored_run}": "run-page",
        f"models/{fitted_model['id']}": "model-states",
    }
    for view, ready in views.items():
        page.goto(f"/#/{view}")
        expect(page.get_by_test_id(ready)).to_be_visible()
        expect(page.get_by_test_id("mode")).not_to_have_text("…")
        fits_the_screen(page)
        screenshot(page, tmp_path, view.replace("/", "-"))
        sizes = overflow(page)
        assert sizes["scrollWidth"] <= sizes["innerWidth"], f"#/{view} scrolls sideways: {sizes}"
        assert not sizes["header"], f"#/{view}: header items past the edge: {sizes}"
        if view == "live":
            box = page.get_by_test_id("estop").bounding_box()
            assert box is not None
            assert box["x"] >= 0 and box["y"] >= 0, box
            assert box["x"] + box["width"] <= PHONE["width"], box
            assert box["y"] + box["height"] <= PHONE["height"], box
