"""The Data view downloads the chosen runs in LeRobot's layout (GET /api/datasets?layout=lerobot):
a zip whose info.json, episodes and video are the run's."""

from __future__ import annotations

import json
import zipfile
from io import BytesIO
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from playwright.sync_api import Page, expect

from tests.browser.conftest import Rest
from tests.browser.test_run_video import recorded_run

pytestmark = [pytest.mark.video, pytest.mark.timeout(300)]


def test_the_data_view_downloads_the_chosen_run_as_a_lerobot_dataset(
    page: Page, rest: Rest, tmp_path: Path
) -> None:
    run, frames = recorded_run(rest)
    page.goto("/#/data")
    table = page.get_by_test_id("runs-table")
    expect(table.get_by_test_id(f"run-check-{run['id']}")).to_be_visible()
    for box in table.locator("input[type=checkbox]").all():
        box.set_checked(box.get_attribute("value") == str(run["id"]))
    button = page.get_by_test_id("download-lerobot")
    expect(button).to_have_text("Download LeRobot (1 run)")
    with page.expect_download() as download_info:
        button.click()
    assert download_info.value.suggested_filename == f"lerobot_runs_{run['id']}.zip"
    path = tmp_path / download_info.value.suggested_filename
    download_info.value.save_as(path)
    with zipfile.ZipFile(path) as dataset:
        info = json.loads(dataset.read("gyre-lerobot/meta/info.json"))
        episodes = pq.read_table(
            BytesIO(dataset.read("gyre-lerobot/meta/episodes/chunk-000/file-000.parquet"))
        ).to_pylist()
        names = dataset.namelist()
    assert (info["codebase_version"], info["total_episodes"]) == ("v3.0", 1)
    assert info["total_frames"] == len(frames)
    assert [(e["gyre/run_id"], e["length"]) for e in episodes] == [(run["id"], len(frames))]
    video = "gyre-lerobot/videos/observation.images.camera/chunk-000/file-000.mp4"
    assert video in names
    expect(button).to_be_enabled()
