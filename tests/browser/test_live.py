"""Live view in a real Chromium: an exploration streams and finishes; e-stop refuses new runs."""

from __future__ import annotations

from pathlib import Path

import pytest
from playwright.sync_api import Page, expect

from tests.browser.conftest import EXPLORATION, EXPLORATION_REVOLUTIONS, Rest, screenshot
from tests.waiting import wait_until

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]


def start_paper_exploration(page: Page) -> None:
    page.get_by_test_id("select-schedule").select_option("paper")
    for name in ("runs", "k_min", "k_max"):
        page.get_by_test_id(f"input-{name}").fill(str(EXPLORATION[name]))
    page.get_by_test_id("start-exploration").click()


def test_exploration_streams_the_trace_and_progress_until_the_run_finishes(
    page: Page, rest: Rest, tmp_path: Path
) -> None:
    page.goto("/#/live")
    expect(page.get_by_test_id("live-connection")).to_have_text("live ●")
    trace = page.get_by_test_id("live-trace")
    bar = page.get_by_test_id("progress-bar")
    run_line = page.get_by_test_id("current-run")

    start_paper_exploration(page)
    expect(page.get_by_test_id("error-message")).to_be_hidden()
    expect(page.get_by_test_id("mode")).to_have_text("exploration")
    expect(run_line).to_have_attribute("data-status", "running")
    run_id = int(run_line.get_attribute("data-run-id") or "0")
    assert rest.get(f"/api/runs/{run_id}")["kind"] == "exploration"

    progress_seen: set[int] = set()
    trace_points_seen: list[int] = []
    trace_ends_seen: list[float] = []  # the newest frame's time: the window fills in 30 s

    def status_seen() -> str | None:
        """The run's status on the page, noting what the progress bar and trace show now."""
        progress_seen.add(int(bar.get_attribute("data-done") or "0"))
        trace_points_seen.append(int(trace.get_attribute("data-points") or "0"))
        trace_ends_seen.append(float(trace.get_attribute("data-t-end") or "nan"))
        if len(progress_seen) == 3:
            screenshot(page, tmp_path, "exploration-running")
        return run_line.get_attribute("data-status")

    wait_until(
        status_seen, lambda status: status != "running", "the exploration to end", interval_s=0.15
    )

    expect(run_line).to_have_attribute("data-status", "completed")
    expect(bar).to_have_attribute("data-done", str(EXPLORATION_REVOLUTIONS))
    expect(bar).to_have_attribute("data-planned", str(EXPLORATION_REVOLUTIONS))
    expect(page.get_by_test_id("mode")).to_have_text("idle")
    intermediate = {done for done in progress_seen if 0 < done < EXPLORATION_REVOLUTIONS}
    assert len(intermediate) >= 3, f"the progress bar did not advance: {sorted(progress_seen)}"
    assert max(trace_points_seen) > 0, "the live trace shows no points"
    ends = [t for t in trace_ends_seen if t == t]
    assert ends and max(ends) > min(ends), "the live trace gained no new frames"
    assert int(trace.get_attribute("data-revolutions") or "0") > 0, "no H̄ per revolution plotted"
    run = rest.get(f"/api/runs/{run_id}")
    assert run["status"] == "completed"
    assert run["revolutions_done"] == EXPLORATION_REVOLUTIONS

    page.get_by_test_id("pause").click()
    frozen = trace.get_attribute("data-points")
    frozen_end = trace.get_attribute("data-t-end")
    page.wait_for_timeout(500)
    assert trace.get_attribute("data-points") == frozen, "the paused trace kept changing"
    assert trace.get_attribute("data-t-end") == frozen_end, "the paused trace took new frames"
    with page.expect_download() as download:
        page.get_by_test_id("download-csv").click()
    csv_lines = Path(download.value.path()).read_text().splitlines()
    assert csv_lines[0] == "t_s,frame,h,h_bar,action,run_id"
    assert len(csv_lines) == int(frozen or "0") + 1
    page.get_by_test_id("pause").click()
    expect(page.get_by_test_id("pause")).to_have_text("Pause")


def test_emergency_stop_puts_the_rig_in_estop_and_a_new_run_is_refused(
    page: Page, rest: Rest, tmp_path: Path
) -> None:
    page.goto("/#/live")
    expect(page.get_by_test_id("mode")).to_have_text("idle")

    page.get_by_test_id("estop").click()
    expect(page.get_by_test_id("mode")).to_have_text("estop")
    assert rest.get("/api/rig")["mode"] == "estop"

    start_paper_exploration(page)
    status, refusal = rest.call("POST", "/api/runs/exploration", EXPLORATION)
    assert status == 409, refusal
    error = page.get_by_test_id("error-message")
    expect(error).to_be_visible()
    expect(error).to_contain_text(refusal["detail"])
    expect(error).to_have_attribute("role", "alert")
    screenshot(page, tmp_path, "estop-refusal")
    assert rest.get("/api/rig")["mode"] == "estop", "the refused start changed the mode"

    page.get_by_test_id("reset").click()
    expect(page.get_by_test_id("mode")).to_have_text("idle")
