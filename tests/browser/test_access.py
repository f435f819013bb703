"""Signing in to the UI, the viewer's read-only UI, and foreign pages that try to move the rig."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import urlsplit

import pytest
from playwright.sync_api import Page, Response, expect

from tests.api.utils import OPERATOR_TOKEN, VIEWER_TOKEN
from tests.browser.conftest import Rest, screenshot

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]


def expect_signed_in(page: Page, role: str) -> None:
    expect(page.get_by_test_id("role")).to_have_text(role)
    expect(page.get_by_test_id("sign-in")).to_be_hidden()
    expect(page.get_by_test_id("live-connection")).to_have_text("live ●")
    expect(page.get_by_test_id("mode")).not_to_have_text("…")


def test_the_url_token_signs_in_and_leaves_the_address_bar(
    signed_out_page: Page, rest: Rest
) -> None:
    page = signed_out_page
    page.goto(f"/?token={OPERATOR_TOKEN}#/live")
    expect_signed_in(page, "operator")
    assert "token" not in page.url and OPERATOR_TOKEN not in page.url, page.url
    assert page.url.endswith("/#/live")
    history = page.evaluate("window.history.length")

    page.get_by_test_id("estop").click()
    expect(page.get_by_test_id("mode")).to_have_text("estop")
    page.get_by_test_id("reset").click()
    expect(page.get_by_test_id("mode")).to_have_text("idle")
    assert rest.get("/api/rig")["mode"] == "idle"
    expect(page.get_by_test_id("camera")).not_to_have_attribute("data-loads", "0")

    page.reload()  # the cookie, not the token, keeps the page signed in
    expect_signed_in(page, "operator")
    assert page.evaluate("window.history.length") == history, "the token stayed in the history"


def test_a_wrong_token_shows_the_sign_in_box_with_the_error_and_the_right_one_signs_in(
    signed_out_page: Page, tmp_path: Path
) -> None:
    page = signed_out_page
    page.goto("/?token=not-the-token#/live")
    expect(page.get_by_test_id("sign-in")).to_be_visible()
    expect(page.get_by_test_id("sign-in-error")).to_contain_text("not valid")
    expect(page.locator("#view")).to_be_hidden()
    assert "not-the-token" not in page.url
    screenshot(page, tmp_path, "wrong-token")

    page.get_by_test_id("token-input").fill(OPERATOR_TOKEN)
    page.get_by_test_id("sign-in-submit").click()
    expect_signed_in(page, "operator")
    expect(page.get_by_test_id("start-exploration")).to_be_enabled()


def test_without_a_token_the_ui_asks_for_one(signed_out_page: Page) -> None:
    page = signed_out_page
    page.goto("/#/data")
    expect(page.get_by_test_id("sign-in")).to_be_visible()
    expect(page.get_by_test_id("sign-in-error")).to_be_hidden()
    expect(page.locator("#view")).to_be_hidden()


def test_a_401_brings_back_the_sign_in_box_and_signing_out_ends_the_session(page: Page) -> None:
    page.goto("/#/live")
    expect_signed_in(page, "operator")
    page.context.clear_cookies()  # the session is gone: the next call gets 401
    expect(page.get_by_test_id("sign-in")).to_be_visible()
    expect(page.get_by_test_id("sign-in-error")).to_contain_text("signed out")
    expect(page.locator("#view")).to_be_hidden()

    page.get_by_test_id("token-input").fill(OPERATOR_TOKEN)
    page.get_by_test_id("sign-in-submit").click()
    expect_signed_in(page, "operator")
    page.get_by_test_id("sign-out").click()
    expect(page.get_by_test_id("sign-in")).to_be_visible()
    page.reload()
    expect(page.get_by_test_id("sign-in")).to_be_visible()
    assert page.context.request.get("/api/rig").status == 401


def test_a_viewer_sees_the_read_only_ui_and_its_emergency_stop_works(
    signed_out_page: Page, rest: Rest, tmp_path: Path
) -> None:
    page = signed_out_page
    page.goto(f"/?token={VIEWER_TOKEN}#/live")
    expect_signed_in(page, "viewer")
    for control in ("start-exploration", "reset", "stop", "select-schedule", "input-runs"):
        expect(page.get_by_test_id(control)).to_be_disabled()
    expect(page.get_by_test_id("pause")).to_be_enabled()  # watching is not changing
    estop = page.get_by_test_id("estop")
    expect(estop).to_be_enabled()
    screenshot(page, tmp_path, "viewer-live")

    estop.click()
    expect(page.get_by_test_id("mode")).to_have_text("estop")
    assert rest.get("/api/rig")["mode"] == "estop"
    expect(page.get_by_test_id("reset")).to_be_disabled()
    expect(page.get_by_test_id("error-message")).to_be_hidden()

    page.get_by_test_id("nav-policies").click()
    for control in ("create-policy", "start-evaluation", "start-control", "select-policy_kind"):
        expect(page.get_by_test_id(control)).to_be_disabled()
    page.get_by_test_id("nav-models").click()
    expect(page.get_by_test_id("fit-model")).to_be_disabled()
    page.get_by_test_id("nav-experiment").click()
    for control in ("start-experiment", "input-seed", "select-size"):
        expect(page.get_by_test_id(control)).to_be_disabled()
    page.get_by_test_id("nav-calibration").click()
    expect(page.get_by_test_id("save-thresholds")).to_be_disabled()
    expect(page.get_by_test_id("slider-min_brightness")).to_be_disabled()
    assert rest.get("/api/rig")["mode"] == "estop", "the viewer's UI left e-stop"


ATTACK_PAGE = """<!doctype html>
<title>not Gyre</title>
<iframe name="sink"></iframe>
<form id="attack" method="POST" action="{target}" target="sink"></form>
<script>
  document.getElementById("attack").submit();
  fetch("{target}", {{ method: "POST", mode: "no-cors", credentials: "include" }});
</script>
"""


class AttackSite:
    """Another web site on this machine: serves a page that POSTs to `target` on load."""

    def __init__(self) -> None:
        self.target = ""
        site = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:
                body = ATTACK_PAGE.format(target=site.target).encode()
                self.send_response(200)
                self.send_header("Content-Type", "text/html; charset=utf-8")
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args: object) -> None:
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.port = self.server.server_address[1]
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture(scope="module")
def attack_site() -> Iterator[AttackSite]:
    site = AttackSite()
    yield site
    site.close()


ATTACK_TIMEOUT_MS = 15_000


@dataclass(frozen=True)
class Answer:
    kind: str  # the request's resource type: "document" (the form) or "fetch"
    status: int
    cookie: str  # the Cookie header the browser sent with it


def attack(gyre_page: Page, site: AttackSite, page_host: str, target: str) -> list[Answer]:
    """Opens the attack page from `page_host` in a new tab beside Gyre's; Gyre's answers to it."""
    site.target = target
    answers: list[Response] = []
    attacker = gyre_page.context.new_page()
    attacker.on("response", lambda response: response.url == target and answers.append(response))
    attacker.goto(f"http://{page_host}:{site.port}/attack.html")
    waited_ms = 0
    while len(answers) < 2 and waited_ms < ATTACK_TIMEOUT_MS:
        attacker.wait_for_timeout(100)
        waited_ms += 100
    seen = sorted(
        (
            Answer(r.request.resource_type, r.status, r.request.header_value("cookie") or "")
            for r in answers
        ),
        key=lambda answer: answer.kind,
    )
    attacker.close()
    kinds = [answer.kind for answer in seen]
    assert kinds == ["document", "fetch"], f"the attack's requests did not reach Gyre: {kinds}"
    return seen


@pytest.mark.parametrize("page_host", ["127.0.0.1", "localhost"])
def test_a_page_of_another_site_cannot_stop_or_reset_the_rig(
    page: Page, rest: Rest, base_url: str, attack_site: AttackSite, page_host: str
) -> None:
    """Another port of this host is the same site (the cookie goes along); localhost is not."""
    page.goto("/#/live")
    expect_signed_in(page, "operator")
    gyre = urlsplit(base_url)
    assert gyre.hostname == "127.0.0.1"

    answers = attack(page, attack_site, page_host, f"{base_url}/api/rig/estop")
    assert all(answer.status == 403 for answer in answers), answers
    if page_host == gyre.hostname:  # same site: the form went with the session cookie
        assert "gyre_session=" in answers[0].cookie, answers
    assert rest.get("/api/rig")["mode"] == "idle", "a foreign page stopped the rig"

    rest.post("/api/rig/estop")
    answers = attack(page, attack_site, page_host, f"{base_url}/api/rig/reset")
    assert all(answer.status == 403 for answer in answers), answers
    assert rest.get("/api/rig")["mode"] == "estop", "a foreign page cleared the e-stop"
