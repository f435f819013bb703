"""The Run page plays the run's video beside its H trace, in step: a click on the trace seeks the
video to that frame, the video's time moves the trace's cursor, the frame's ball and patch are
drawn over the image, and the run downloads as MCAP."""

from __future__ import annotations

from playwright.sync_api import Page, expect

from tests.browser.conftest import Rest
from tests.waiting import wait_until

PLAN = "a1*8,a0*6"


def recorded_run(rest: Rest) -> tuple[dict, list[dict]]:
    run = rest.post("/api/runs/exploration", {"schedule": "plan", "plan": PLAN})
    rest.wait_run(run["id"])
    run = wait_until(
        lambda: rest.get(f"/api/runs/{run['id']}"),
        lambda run: run["video"]["status"] == "complete",
        "the run's video to be written",
    )
    frames = rest.get(f"/api/runs/{run['id']}/frames?limit=5000")["items"]
    return run, frames


def shown_index(page: Page) -> str | None:
    return page.get_by_test_id("video-frame").get_attribute("data-index")


def seek(page: Page, seconds: float) -> None:
    page.evaluate(
        """async (seconds) => {
            const video = document.querySelector('[data-testid=run-video-player]');
            video.pause();
            const seeked = new Promise(
                (done) => video.addEventListener('seeked', done, { once: true })
            );
            video.currentTime = seconds;
            await seeked;
        }""",
        seconds,
    )


def test_the_run_page_plays_its_video_in_step_with_the_trace(page: Page, rest: Rest) -> None:
    run, frames = recorded_run(rest)
    period_s, lead_in = run["video"]["frame_period_s"], run["video"]["lead_in_frames"]
    page.goto(f"/#/runs/{run['id']}")
    player = page.get_by_test_id("run-video-player")
    expect(player).to_be_visible()
    wait_until(
        lambda: page.evaluate(
            "document.querySelector('[data-testid=run-video-player]').readyState"
        ),
        lambda state: state >= 2,
        "the video to load",
    )
    expect(page.get_by_test_id("video-frame")).to_contain_text("lead-in")  # time 0: the holds

    # The video's time moves the cursor: frame 37 is shown from its pts × the period.
    target = frames[37]
    seek(page, (target["video_pts"] + 0.25) * period_s)
    expect(page.get_by_test_id("video-frame")).to_have_attribute("data-index", "37")
    expect(page.get_by_test_id("trace-cursor")).to_have_attribute("data-index", "37")
    expect(page.get_by_test_id("video-frame")).to_contain_text("revolution 4")
    ball = target["ball"]
    painted = page.evaluate(
        """([x, y]) => {
            const canvas = document.querySelector('[data-testid=run-video-overlay]');
            const [left, top] = [Math.round(x) - 6, Math.round(y) - 6];
            const ring = canvas.getContext('2d').getImageData(left, top, 13, 13);
            return ring.data.filter((value, i) => i % 4 === 3 && value > 0).length;
        }""",
        ball,
    )
    assert painted > 0, "the ball's mark is drawn over the frame"

    # A click on the trace seeks the video to the frame under it, and the cursor goes there.
    over = page.locator("[data-testid=run-trace] .u-over")
    box = over.bounding_box()
    page.mouse.click(box["x"] + 0.7 * box["width"], box["y"] + box["height"] / 2)
    expect(page.get_by_test_id("video-frame")).not_to_have_attribute("data-index", "37")
    picked = int(shown_index(page))
    assert 0.6 * len(frames) < picked < 0.8 * len(frames)
    expect(page.get_by_test_id("trace-cursor")).to_have_attribute("data-index", str(picked))
    now = page.evaluate("document.querySelector('[data-testid=run-video-player]').currentTime")
    assert abs(now - (frames[picked]["video_pts"] + 0.5) * period_s) < 1e-3
    assert frames[picked]["video_pts"] == lead_in + picked

    # Playing moves the cursor along.
    page.evaluate("document.querySelector('[data-testid=run-video-player]').play()")
    wait_until(
        lambda: int(shown_index(page) or 0), lambda index: index > picked, "the cursor to move"
    )
    page.evaluate("document.querySelector('[data-testid=run-video-player]').pause()")
    assert page.get_by_test_id("trace-cursor").get_attribute("data-index") is not None

    with page.expect_download() as download:
        page.get_by_test_id("download-mcap").click()
    assert download.value.suggested_filename == f"run_{run['id']}.mcap"
