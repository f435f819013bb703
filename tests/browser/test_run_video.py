"""The Run page plays the run's video beside its H trace, in step: a click on the trace seeks the
video to that frame, the video's time moves the trace's cursor, the frame's ball and patch are
drawn over the image, and the run downloads as MCAP. And issue 24's done-when: the paper's
530-revolution exploration keeps its video, plays, is re-visioned and opens from its MCAP."""

from __future__ import annotations

import urllib.request
from pathlib import Path

import pytest
from playwright.sync_api import Page, expect

from app.storage.video import read_video
from app.vision.thresholds import VisionThresholds
from tests.api.test_mcap import read_mcap
from tests.browser.conftest import Rest
from tests.video_frames import H_LOSS_PX, is_tie
from tests.waiting import wait_until

pytestmark = pytest.mark.video  # the test's servers keep their videos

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
    page.get_by_test_id("run-video-player").evaluate(
        """async (video, seconds) => {
            video.pause();
            const seeked = new Promise(
                (done) => video.addEventListener('seeked', done, { once: true })
            );
            video.currentTime = seconds;
            await seeked;
        }""",
        seconds,
    )


def open_run_page(page: Page, run_id: int) -> None:
    """The run's page, once its frames are in and its video has loaded its first frame."""
    page.goto(f"/#/runs/{run_id}")
    expect(page.get_by_test_id("video-frame")).not_to_contain_text("loading")
    player = page.get_by_test_id("run-video-player")
    wait_until(
        lambda: player.evaluate("video => video.readyState"),
        lambda state: state >= 2,
        "the video to load",
    )


def test_the_run_page_plays_its_video_in_step_with_the_trace(page: Page, rest: Rest) -> None:
    run, frames = recorded_run(rest)
    period_s, lead_in = run["video"]["frame_period_s"], run["video"]["lead_in_frames"]
    open_run_page(page, run["id"])
    expect(page.get_by_test_id("video-frame")).to_contain_text("lead-in")  # time 0: the holds

    # The video's time moves the cursor: frame 37 is shown from its pts × the period.
    target = frames[37]
    seek(page, (target["video_pts"] + 0.25) * period_s)
    expect(page.get_by_test_id("video-frame")).to_have_attribute("data-index", "37")
    expect(page.get_by_test_id("trace-cursor")).to_have_attribute("data-index", "37")
    expect(page.get_by_test_id("video-frame")).to_contain_text("revolution 4")
    ball = target["ball"]
    painted = page.get_by_test_id("run-video-overlay").evaluate(
        """(canvas, [x, y]) => {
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
    now = page.get_by_test_id("run-video-player").evaluate("video => video.currentTime")
    assert abs(now - (frames[picked]["video_pts"] + 0.5) * period_s) < 1e-3
    assert frames[picked]["video_pts"] == lead_in + picked

    # Playing moves the cursor along.
    page.get_by_test_id("run-video-player").evaluate("video => video.play()")
    wait_until(
        lambda: int(shown_index(page) or 0), lambda index: index > picked, "the cursor to move"
    )
    page.get_by_test_id("run-video-player").evaluate("video => video.pause()")
    assert page.get_by_test_id("trace-cursor").get_attribute("data-index") is not None

    with page.expect_download() as download:
        page.get_by_test_id("download-mcap").click()
    assert download.value.suggested_filename == f"run_{run['id']}.mcap"


def download(rest: Rest, path: str, to: Path) -> Path:
    with urllib.request.urlopen(rest.request("GET", path), timeout=120) as response:
        to.write_bytes(response.read())
    return to


@pytest.mark.slow
def test_a_530_revolution_exploration_keeps_its_video_plays_is_revisioned_and_opens_as_mcap(
    page: Page, rest: Rest, tmp_path: Path
) -> None:
    """Issue 24's done-when, end to end on the simulated rig."""
    run = rest.post("/api/runs/exploration", {"schedule": "paper"})
    assert rest.wait_run(run["id"])["status"] == "completed"
    run = wait_until(
        lambda: rest.get(f"/api/runs/{run['id']}"),
        lambda run: run["video"]["status"] != "recording",
        "the run's video to be written",
    )
    video = run["video"]
    frames = rest.get(f"/api/runs/{run['id']}/frames?limit=5000")["items"]
    transitions = rest.get(f"/api/runs/{run['id']}/transitions?limit=1000")["items"]
    assert run["revolutions_done"] == len(transitions) == 530 and len(frames) == 8 * 530
    assert video["status"] == "complete" and video["dropped_frames"] == 0
    assert video["frames"] == video["lead_in_frames"] + len(frames)

    # Seen again with its own thresholds: the same transitions, within the codec's loss.
    # 4240 frames decoded and detected in the request (about 6 CPU seconds): give a loaded
    # machine time for it.
    derived = rest.post(f"/api/runs/{run['id']}/revision", {"thresholds": {}}, timeout_s=180)
    again = rest.get(f"/api/runs/{derived['id']}/transitions?limit=1000")["items"]
    assert [(t["action"], t["valid"]) for t in again] == [
        (t["action"], t["valid"]) for t in transitions
    ]
    images = dict(
        read_video(
            download(rest, f"/api/runs/{run['id']}/video", tmp_path / "v.mp4"),
            video["frame_period_s"],
        )
    )
    thresholds = VisionThresholds.model_validate(run["provenance"]["thresholds"])
    tied = {f["revolution"] for f in frames if is_tie(images[f["video_pts"]], thresholds)}
    assert len(tied) <= 0.1 * len(transitions)
    for seen, recorded in zip(again, transitions, strict=True):
        if recorded["h_bar"] is not None and seen["index"] not in tied:
            assert abs(seen["h_bar"] - recorded["h_bar"]) <= H_LOSS_PX, seen["index"]

    # It plays in the Run page, in step with its trace, late in the run too.
    open_run_page(page, run["id"])
    target = frames[4000]
    seek(page, (target["video_pts"] + 0.25) * video["frame_period_s"])
    expect(page.get_by_test_id("video-frame")).to_have_attribute("data-index", "4000")
    expect(page.get_by_test_id("trace-cursor")).to_have_attribute("data-index", "4000")

    # It opens from its MCAP: every frame's image, every revolution's H̄ and action.
    topics = read_mcap(download(rest, f"/api/runs/{run['id']}/mcap", tmp_path / "run.mcap"))
    counts = {topic: entry["count"] for topic, entry in topics["topics"].items()}
    assert counts == {
        "/camera": 4240,
        "/camera/detections": 4240,
        "/vision/h": 4240,
        "/servo/targets": 4240,
        "/h_bar": 530,
        "/action": 530,
    }
    camera_times = [time for time, _ in topics["topics"]["/camera"]["messages"]]
    span_s = (camera_times[-1] - camera_times[0]) / 1e9
    assert span_s == pytest.approx(frames[-1]["t"] - frames[0]["t"], abs=1e-6)
