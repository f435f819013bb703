"""E-stop in a real Chromium: never refused to a signed-in operator or viewer, one key from every
view, and never shown older than it is (a status answer from before an e-stop does not undo it)."""

from __future__ import annotations

from pathlib import Path

import pytest
from playwright.sync_api import Page, Response, Route, expect

from tests.api.utils import OPERATOR_TOKEN, VIEWER_TOKEN
from tests.browser.conftest import Rest, screenshot, sign_in
from tests.waiting import wait_until

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

VIEWS = ("live", "data", "models", "policies", "experiment", "calibration")


def expect_signed_in(page: Page, role: str) -> None:
    expect(page.get_by_test_id("role")).to_have_text(role)
    expect(page.get_by_test_id("mode")).not_to_have_text("…")


def csrf_cookie(page: Page) -> str:
    return next(c["value"] for c in page.context.cookies() if c["name"] == "gyre_csrf")


def expect_estop(page: Page, rest: Rest) -> None:
    expect(page.get_by_test_id("mode")).to_have_text("estop")
    expect(page.get_by_test_id("error-message")).to_be_hidden()
    assert rest.get("/api/rig")["mode"] == "estop"


def test_estop_works_after_a_second_tab_signed_in(page: Page, rest: Rest) -> None:
    page.goto("/#/live")
    expect_signed_in(page, "operator")
    first_token = csrf_cookie(page)

    second = page.context.new_page()  # the operator who lost the first tab opens the ready URL
    second.goto(f"/?token={OPERATOR_TOKEN}#/data")
    expect_signed_in(second, "operator")
    assert csrf_cookie(page) != first_token, "the second sign-in did not replace the session"

    page.get_by_test_id("estop").click()
    expect_estop(page, rest)
    second.close()


def test_estop_is_retried_when_the_session_is_renewed_while_it_is_on_its_way(
    page: Page, rest: Rest
) -> None:
    """The session changes between the page reading the CSRF cookie and the server reading the
    request: the server refuses it (403), and the UI retries once with the cookie read afresh."""
    page.goto("/#/data")
    expect_signed_in(page, "operator")
    statuses: list[int] = []
    page.on("response", lambda r: r.url.endswith("/api/rig/estop") and statuses.append(r.status))

    def renew_first(route: Route) -> None:
        if not statuses and not renewed:
            renewed.append(sign_in(page.context, OPERATOR_TOKEN))
            # The request keeps its old CSRF header; the browser's cookies are the new session's.
            cookies = "; ".join(f"{c['name']}={c['value']}" for c in page.context.cookies())
            route.continue_(headers={**route.request.headers, "cookie": cookies})
        else:
            route.continue_()

    renewed: list[dict] = []
    page.route("**/api/rig/estop", renew_first)
    # The live socket may show the e-stop before the browser hands its answers over: wait for
    # the retried request's answer itself.
    with page.expect_response(lambda r: r.url.endswith("/api/rig/estop") and r.status == 200):
        page.keyboard.press("Escape")
    expect_estop(page, rest)
    assert statuses == [403, 200], statuses


def test_a_viewer_stops_the_rig_by_key_from_a_text_field_after_another_tab_signed_in(
    signed_out_page: Page, rest: Rest, tmp_path: Path
) -> None:
    page = signed_out_page
    page.goto(f"/?token={VIEWER_TOKEN}#/live")
    expect_signed_in(page, "viewer")
    second = page.context.new_page()
    second.goto(f"/?token={VIEWER_TOKEN}#/policies")
    expect_signed_in(second, "viewer")
    second.close()

    window = page.get_by_test_id("input-window_s")
    window.focus()
    expect(window).to_be_focused()
    page.keyboard.press("Escape")
    expect_estop(page, rest)
    screenshot(page, tmp_path, "viewer-estop-by-key")


def test_the_estop_key_stops_the_rig_from_every_view_and_from_a_text_field(
    page: Page, rest: Rest
) -> None:
    page.goto("/#/live")
    expect_signed_in(page, "operator")
    estop = page.get_by_test_id("estop")
    expect(estop).to_have_attribute("aria-keyshortcuts", "Escape")
    expect(estop).to_contain_text("Esc")
    for view in VIEWS:
        page.get_by_test_id(f"nav-{view}").click()
        expect(page.locator("#view")).to_have_attribute("data-view", view)
        expect(page.get_by_test_id("estop")).to_be_visible()
        if view == "models":  # typing into a text field, the key still stops the rig
            seeds = page.get_by_test_id("input-seeds")
            seeds.fill("0,1")
            seeds.press("Escape")
            expect(seeds).to_have_value("0,1")
        else:
            page.keyboard.press("Escape")
        expect_estop(page, rest)
        rest.post("/api/rig/reset")
        expect(page.get_by_test_id("mode")).to_have_text("idle")


def test_a_status_answer_from_before_an_estop_does_not_undo_it_on_screen(
    page: Page, rest: Rest
) -> None:
    page.goto("/#/live")
    expect_signed_in(page, "operator")
    expect(page.get_by_test_id("mode")).to_have_text("idle")
    # Every mode the header shows from now on, in order.
    page.evaluate(
        """() => {
          const mode = document.querySelector('[data-testid="mode"]');
          window.modesShown = [];
          new MutationObserver(() => window.modesShown.push(mode.textContent))
            .observe(mode, { childList: true, characterData: true, subtree: true });
        }"""
    )
    held: list[tuple[Route, object]] = []
    passed: list[Route] = []
    polls_after: list[Response] = []

    def hold_one(route: Route) -> None:
        if held:
            passed.append(route)
            route.continue_()
        else:  # answered by the server now (idle), handed to the page only after the e-stop
            held.append((route, route.fetch()))

    page.route("**/api/rig", hold_one)
    wait_until(lambda: (page.wait_for_timeout(50), held)[1], what="a status poll to hold")
    assert held[0][1].json()["mode"] == "idle"  # type: ignore[attr-defined]

    page.evaluate("window.modesShown = []")  # the held poll is the one in flight: none answers now
    page.get_by_test_id("estop").click()
    expect(page.get_by_test_id("mode")).to_have_text("estop")
    page.wait_for_timeout(2500)  # two and a half poll periods
    assert not passed, "a poll was sent while another was in flight"
    page.on("response", lambda r: r.url.endswith("/api/rig") and polls_after.append(r))
    route, answer = held[0]
    route.fulfill(response=answer)  # type: ignore[arg-type]
    # One poll in flight at a time: the next is sent only once the held one is answered.
    wait_until(lambda: (page.wait_for_timeout(50), len(polls_after) >= 2)[1], what="a later poll")
    expect(page.get_by_test_id("mode")).to_have_text("estop")
    shown = page.evaluate("window.modesShown")
    assert shown and set(shown) == {"estop"}, f"the header showed an older state: {shown}"
