"""Views that clean up after themselves, in a real Chromium: leaving a view aborts its requests and
nothing of it reaches the next; the live socket backs off (longer when the server is full); signing
out tears the view down; a failure says whether the server refused or could not be reached."""

from __future__ import annotations

import contextlib
import itertools
from pathlib import Path

import pytest
from playwright.sync_api import Page, Request, Route, WebSocketRoute, expect

from tests.browser.conftest import Rest, screenshot
from tests.waiting import wait_until

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

FULL_REASON = "too many live clients: at most 64 at once (GYRE_MAX_LIVE_CLIENTS)"


def pump_until(page: Page, condition, what: str):  # type: ignore[no-untyped-def]
    """Waits for a condition that Playwright's events make true (the page's timer pumps them)."""
    return wait_until(lambda: (page.wait_for_timeout(50), condition())[1], what=what)


@pytest.mark.parametrize("page_kind", ["runs", "models"])
def test_leaving_a_page_aborts_its_request_and_writes_nothing_into_the_next_view(
    page: Page, explored_run: int, fitted_model: dict, page_kind: str, tmp_path: Path
) -> None:
    item = explored_run if page_kind == "runs" else fitted_model["id"]
    held: list[Route] = []
    failed: list[Request] = []
    page.route(f"**/api/{page_kind}/{item}", lambda route: held.append(route))
    page.on("requestfailed", lambda request: failed.append(request))
    page.goto(f"/#/{page_kind}/{item}")
    pump_until(page, lambda: held, f"GET /api/{page_kind}/{item}")

    page.get_by_test_id("nav-policies").click()
    expect(page.locator("#view")).to_have_attribute("data-view", "policies")
    pump_until(page, lambda: failed, "the left page's request to be aborted")
    assert failed[0].url.endswith(f"/api/{page_kind}/{item}"), failed[0].url
    # Too late: the page gave it up (Playwright may already count the route as handled).
    with contextlib.suppress(Exception):
        held[0].continue_()
    expect(page.get_by_test_id("fig3-plot")).to_be_visible()
    page.wait_for_timeout(500)
    expect(page.get_by_test_id("run-page")).to_have_count(0)
    expect(page.get_by_test_id("model-page")).to_have_count(0)
    expect(page.get_by_test_id("error-message")).to_be_hidden()
    screenshot(page, tmp_path, "next-view")


def live_attempts(page: Page, close_code: int | None) -> list[WebSocketRoute]:
    """Answers each live socket by closing it (with `close_code`, or a plain close); the sockets."""
    sockets: list[WebSocketRoute] = []

    def answer(ws: WebSocketRoute) -> None:
        sockets.append(ws)
        if close_code is None:
            ws.close()
        else:
            ws.close(code=close_code, reason=FULL_REASON)

    page.route_web_socket("**/api/live", answer)
    return sockets


CLOCK_STEP_MS = 500


def reconnect_gaps_s(page: Page, sockets: list[WebSocketRoute], count: int) -> list[float]:
    """Runs the page's fake clock in small steps until `count` more sockets opened; the page-clock
    time between one socket and the next, each to within a step and the events' round trip."""
    opened = [page.evaluate("Date.now()")]
    while len(opened) <= count:
        seen = len(sockets)
        page.clock.run_for(CLOCK_STEP_MS)
        page.wait_for_timeout(20)
        if len(sockets) > seen:
            opened.append(page.evaluate("Date.now()"))
        assert opened[-1] - opened[0] < 600_000, "the socket stopped reconnecting"
    return [(b - a) / 1000 for a, b in itertools.pairwise(opened)]


def expect_gaps(gaps: list[float], delays: list[float]) -> None:
    for gap, delay in zip(gaps, delays, strict=True):
        assert delay <= gap <= delay + 1, f"reconnected after {gap} s, not {delay} s: {gaps}"


def paused_clock(page: Page) -> None:
    """The page's timers fake and still: only `clock.run_for` moves them."""
    page.clock.install(time=0)
    page.clock.pause_at(1000)


def test_the_live_socket_backs_off_exponentially_up_to_its_cap(page: Page) -> None:
    paused_clock(page)
    sockets = live_attempts(page, None)
    page.goto("/#/data")
    pump_until(page, lambda: sockets, "the first live socket")
    expect(page.get_by_test_id("live-connection")).to_have_text(
        "live: disconnected, retrying in 1 s"
    )
    expect_gaps(reconnect_gaps_s(page, sockets, 7), [1, 2, 4, 8, 16, 30, 30])


def test_a_full_server_1013_makes_the_socket_wait_longer_and_says_so(page: Page) -> None:
    paused_clock(page)
    sockets = live_attempts(page, 1013)
    page.goto("/#/live")
    pump_until(page, lambda: sockets, "the first live socket")
    link = page.get_by_test_id("live-connection")
    expect(link).to_have_text(f"live: server full ({FULL_REASON}), retrying in 15 s")
    expect(link).to_have_attribute("data-state", "full")
    expect_gaps(reconnect_gaps_s(page, sockets, 6), [15, 15, 15, 15, 16, 30])


def test_signing_out_tears_the_view_down(page: Page) -> None:
    page.goto("/#/live")
    expect(page.get_by_test_id("camera")).not_to_have_attribute("data-loads", "0")
    expect(page.locator("#view > *")).not_to_have_count(0)
    page.get_by_test_id("sign-out").click()
    expect(page.get_by_test_id("sign-in")).to_be_visible()
    expect(page.locator("#view > *")).to_have_count(0)
    requests: list[str] = []
    page.on("request", lambda request: "/api/" in request.url and requests.append(request.url))
    page.wait_for_timeout(3000)  # longer than the camera's retry and the status poll
    assert requests == [], f"the torn-down view still calls the API: {requests}"


def test_a_failure_says_whether_the_server_refused_or_could_not_be_reached(
    page: Page, rest: Rest, tmp_path: Path
) -> None:
    page.route("**/api/policies?*", lambda route: route.abort("connectionrefused"))
    page.goto("/#/policies")
    error = page.get_by_test_id("error-message")
    expect(error).to_contain_text("Load policies failed: the server could not be reached")
    expect(error).to_contain_text("network error")
    expect(error).to_have_attribute("data-kind", "unreachable")
    screenshot(page, tmp_path, "unreachable")
    page.unroute("**/api/policies?*")

    page.get_by_test_id("nav-live").click()
    rest.post("/api/rig/estop")
    expect(page.get_by_test_id("mode")).to_have_text("estop")
    page.get_by_test_id("start-exploration").click()
    status, refusal = rest.call("POST", "/api/runs/exploration", {"schedule": "plan", "plan": "a1"})
    assert status == 409, refusal
    expect(error).to_contain_text(
        f"Start exploration refused by the server (409): {refusal['detail']}"
    )
    expect(error).to_have_attribute("data-kind", "refused")
