"""A camera URL's password stays secret: a rig file whose OpenCV camera cannot be opened puts its
fault on the status, in the log and in the provenance of the runs it would start, never the
password."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import pytest

from app.config import Settings
from app.main import create_app
from tests.api.utils import TEST_ACCESS, operator_client
from tests.hardware.servo_emulator import ServoEmulator

pytestmark = [pytest.mark.timeout(60)]

# Loopback, a port where nothing listens: OpenCV's open fails at once (the fault path). Each
# rig file's [camera] source, and the source as every output shows it.
SOURCES = {
    "in the URL": (
        'source = "rtsp://admin:s3cret@127.0.0.1:9/stream"',
        "rtsp://admin:***@127.0.0.1:9/stream",
    ),
    "apart": (
        'source = "rtsp://admin@127.0.0.1:9/stream"\npassword = "s3cret"',
        "rtsp://admin@127.0.0.1:9/stream",
    ),
    "in the query": (
        'source = "http://127.0.0.1:9/video?user=admin&pwd=s3cret"',
        "http://127.0.0.1:9/video?user=admin&pwd=***",
    ),
}


@pytest.mark.parametrize("where", SOURCES)
def test_a_camera_password_shows_nowhere(
    tmp_path: Path, emulator: ServoEmulator, caplog: pytest.LogCaptureFixture, where: str
) -> None:
    camera, shown = SOURCES[where]
    rig_file = tmp_path / "rig.toml"
    rig_file.write_text(
        f'name = "secret-rig"\nkind = "real"\n\n'
        f'[servo]\nprotocol = "minissc"\nport = "{emulator.link_path}"\n\n'
        f"[camera]\n{camera}\nframe_timeout_s = 0.2\n"
    )
    settings = Settings(
        rig=str(rig_file),
        db_url=f"sqlite:///{tmp_path / 'gyre.db'}",
        frontend_dir=tmp_path / "no-frontend",
        fit_warm_up=False,
        **TEST_ACCESS,
    )
    caplog.set_level(logging.DEBUG)
    fault = f"cannot open camera {shown!r}"
    with operator_client(create_app(settings)) as client:
        status = client.get("/api/rig")
        assert status.json()["faults"] == [f"driver fault at start-up: {fault}"]
        reset = client.post("/api/rig/reset")  # reconnecting fails again: the fault in a 409
        assert reset.status_code == 409 and fault in reset.json()["detail"]
        provenance = client.app.state.rig.provenance()  # what each run started now stores
        camera_section = provenance["rig_file"]["camera"]
        assert camera_section["source"] == shown
        assert camera_section["password"] == (None if where != "apart" else "**********")
        seen = [status.text, reset.text, client.get("/api/rig").text, json.dumps(provenance)]
    seen += [record.getMessage() for record in caplog.records]
    seen += [record.exc_text or "" for record in caplog.records]
    assert not [text for text in seen if "s3cret" in text]
