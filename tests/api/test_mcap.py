"""A run exported as MCAP (`gyre export --format mcap`, GET /api/runs/{id}/mcap) and read back
with the `mcap` reader: every channel, its schema, its message count and its time range, the
messages' values against the run's rows, and the provenance as metadata."""

from __future__ import annotations

import json
from collections import defaultdict
from datetime import UTC, datetime
from pathlib import Path

import cv2
import numpy as np
import pytest
from fastapi.testclient import TestClient
from mcap.reader import make_reader
from sqlalchemy import update
from typer.testing import CliRunner

from app.cli import cli
from app.storage import mcap_export
from app.storage.models import FrameRow, Run
from tests.api.test_datasets import one_line_refusal
from tests.api.utils import explore
from tests.video_frames import all_items, finished_video

pytestmark = pytest.mark.video  # the test's servers keep their videos

WELL_KNOWN = {
    "/camera": "foxglove.CompressedImage",
    "/camera/detections": "foxglove.ImageAnnotations",
}
JSON_TOPICS = {
    "/vision/h": "gyre.FrameH",
    "/servo/targets": "gyre.ServoTargets",
    "/h_bar": "gyre.RevolutionHBar",
    "/action": "gyre.RevolutionAction",
}


def read_mcap(path: Path) -> dict:
    """The file as the reference reader sees it: per topic its schema, encodings, messages (log
    time, bytes), the summary's counts; and the metadata records."""
    topics: dict = defaultdict(lambda: {"messages": []})
    with path.open("rb") as handle:
        reader = make_reader(handle)
        summary = reader.get_summary()
        counts = summary.statistics.channel_message_counts
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            topics[channel.topic] |= {
                "schema": schema.name,
                "schema_encoding": schema.encoding,
                "encoding": channel.message_encoding,
                "count": counts.get(channel.id, 0),
            }
        for _, channel, message in reader.iter_messages(log_time_order=True):
            topics[channel.topic]["messages"].append((message.log_time, message.data))
        metadata = {record.name: record.metadata for record in reader.iter_metadata()}
    return {"topics": dict(topics), "metadata": metadata}


def jpeg_in(message: bytes) -> np.ndarray:
    """The JPEG a foxglove.CompressedImage message carries (its `data` field), decoded."""
    start, end = message.index(b"\xff\xd8\xff"), message.rindex(b"\xff\xd9") + 2
    image = cv2.imdecode(np.frombuffer(message[start:end], np.uint8), cv2.IMREAD_COLOR)
    assert image is not None
    return image


@pytest.fixture
def run(client: TestClient) -> dict:
    run = explore(client, "a1*6,a0*3")
    return finished_video(client, run["id"])


def test_an_exported_run_opens_with_every_channel_count_and_time_range(
    client: TestClient, run: dict, tmp_path: Path
) -> None:
    response = client.get(f"/api/runs/{run['id']}/mcap")
    assert response.status_code == 200, response.text
    assert f'filename="run_{run["id"]}.mcap"' in response.headers["content-disposition"]
    path = tmp_path / "run.mcap"
    path.write_bytes(response.content)
    read = read_mcap(path)
    topics = read["topics"]
    assert set(topics) == set(WELL_KNOWN) | set(JSON_TOPICS)
    for topic, name in WELL_KNOWN.items():
        assert (topics[topic]["schema"], topics[topic]["encoding"]) == (name, "protobuf")
    for topic, name in JSON_TOPICS.items():
        assert (topics[topic]["schema"], topics[topic]["encoding"]) == (name, "json")
        assert topics[topic]["schema_encoding"] == "jsonschema"

    frames = all_items(client, f"/api/runs/{run['id']}/frames")
    transitions = all_items(client, f"/api/runs/{run['id']}/transitions")
    assert len(frames) == 72 and len(transitions) == 9
    per_frame = ("/camera", "/camera/detections", "/vision/h", "/servo/targets")
    for topic in topics:
        expected = len(frames) if topic in per_frame else len(transitions)
        assert topics[topic]["count"] == len(topics[topic]["messages"]) == expected, topic

    started_ns = round(datetime.fromisoformat(run["started_at"]).timestamp() * 1e9)
    frame_ns = [started_ns + round((f["t"] - frames[0]["t"]) * 1e9) for f in frames]
    last_of_revolution = [frame_ns[8 * r + 7] for r in range(len(transitions))]
    for topic in topics:
        times = [time for time, _ in topics[topic]["messages"]]
        assert times == (frame_ns if topic in per_frame else last_of_revolution), topic
    assert frame_ns[-1] - frame_ns[0] == pytest.approx(71 * 0.09e9, abs=1e6)

    h = [json.loads(data) for _, data in topics["/vision/h"]["messages"]]
    assert [(m["index"], m["h_px"], m["ok"]) for m in h] == [
        (f["index"], f["h"], f["ok"]) for f in frames
    ]
    targets = [json.loads(data) for _, data in topics["/servo/targets"]["messages"]]
    assert [(m["target_1_notches"], m["target_2_notches"]) for m in targets] == [
        tuple(f["targets"]) for f in frames
    ]
    h_bar = [json.loads(data) for _, data in topics["/h_bar"]["messages"]]
    assert [(m["h_bar_px"], m["valid"]) for m in h_bar] == [
        (t["h_bar"], t["valid"]) for t in transitions
    ]
    actions = [json.loads(data) for _, data in topics["/action"]["messages"]]
    assert [m["action"] for m in actions] == ["a1"] * 6 + ["a0"] * 3
    assert [m["a1"] for m in actions] == [1] * 6 + [0] * 3
    image = jpeg_in(topics["/camera"]["messages"][10][1])
    assert image.shape == (120, 160, 3)

    metadata = read["metadata"]
    assert metadata["run"]["id"] == str(run["id"]) and metadata["run"]["kind"] == "exploration"
    assert json.loads(metadata["provenance"]["thresholds"]) == run["provenance"]["thresholds"]
    assert json.loads(metadata["provenance"]["sim"])["seed"] == run["provenance"]["sim"]["seed"]


def test_gyre_export_format_mcap_writes_one_run_to_a_new_file(
    client: TestClient, run: dict, tmp_path: Path
) -> None:
    url = client.app.state.settings.db_url
    out = tmp_path / "run.mcap"
    args = ["export", "--format", "mcap", "--runs", str(run["id"]), "--out", str(out)]
    result = CliRunner().invoke(cli, [*args, "--db", url])
    assert result.exit_code == 0, result.output
    assert "72 /camera" in result.output and "9 /h_bar" in result.output
    assert read_mcap(out)["topics"]["/camera"]["count"] == 72
    again = CliRunner().invoke(cli, [*args, "--db", url])
    assert again.exit_code == 1 and "exists" in again.output
    two = CliRunner().invoke(
        cli, ["export", "--format", "mcap", "--runs", "1,2", "--out", str(tmp_path / "x.mcap")]
    )
    assert two.exit_code == 2 and "one run" in two.output
    missing_out = str(tmp_path / "y.mcap")
    missing = CliRunner().invoke(
        cli, ["export", "--format", "mcap", "--runs", "99", "--out", missing_out, "--db", url]
    )
    assert missing.exit_code == 1 and "run 99 not found" in missing.output
    assert client.get("/api/runs/99/mcap").status_code == 404


def set_1960_start(session, run_id: int) -> None:
    session.get(Run, run_id).started_at = datetime(1960, 5, 1, tzinfo=UTC)


def set_far_frame_time(session, run_id: int) -> None:
    session.execute(
        update(FrameRow).where(FrameRow.run_id == run_id, FrameRow.index == 3), {"t": 1e12}
    )


@pytest.mark.parametrize("edit", [set_1960_start, set_far_frame_time])
def test_a_run_whose_times_mcap_cannot_hold_is_refused_and_leaves_no_file(
    client: TestClient, tmp_path: Path, edit
) -> None:
    run_id = explore(client, "a1*2")["id"]
    with client.app.state.session_factory.begin() as session:
        edit(session, run_id)
    out = tmp_path / "run.mcap"
    args = ["export", "--format", "mcap", "--runs", str(run_id), "--out", str(out)]
    result = CliRunner().invoke(cli, [*args, "--db", client.app.state.settings.db_url])
    refusal = one_line_refusal(result)
    assert f"run {run_id} cannot be written as MCAP" in refusal and "1970 to 2106" in refusal
    assert not out.exists()
    response = client.get(f"/api/runs/{run_id}/mcap")
    assert response.status_code == 409 and "1970 to 2106" in response.json()["detail"]


def test_an_export_that_fails_midway_leaves_no_part_of_a_file_and_the_retry_writes_it(
    client: TestClient, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run_id = explore(client, "a1*2")["id"]
    out = tmp_path / "run.mcap"
    args = ["export", "--format", "mcap", "--runs", str(run_id), "--out", str(out)]
    args += ["--db", client.app.state.settings.db_url]

    def disk_full(*_args) -> None:
        raise OSError(28, "No space left on device")

    with monkeypatch.context() as patched:
        patched.setattr(mcap_export, "_marks", disk_full)  # after the file is made
        failed = CliRunner().invoke(cli, args)
    assert isinstance(failed.exception, OSError) and not out.exists()
    again = CliRunner().invoke(cli, args)
    assert again.exit_code == 0, again.output
    assert read_mcap(out)["topics"]["/vision/h"]["count"] == 16
