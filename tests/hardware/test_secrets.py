"""Redaction of secret rig values: URL passwords and secret query values, nothing else."""

from __future__ import annotations

import pytest

from hardware.camera.opencv import OpenCVCameraConfig
from hardware.secrets import redact, redact_json


@pytest.mark.parametrize(
    ("text", "shown"),
    [
        ("rtsp://admin:s3cret@cam/stream", "rtsp://admin:***@cam/stream"),
        ("rtsp://admin:p@ss:w@cam:554/s", "rtsp://admin:***@cam:554/s"),  # an @ in the password
        (
            "http://cam/video?user=admin&pwd=s3cret&fps=5",
            "http://cam/video?user=admin&pwd=***&fps=5",
        ),
        (
            "cannot open 'rtsp://a:x@h/1' nor 'rtsp://b:y@h/2'",
            "cannot open 'rtsp://a:***@h/1' nor 'rtsp://b:***@h/2'",
        ),
        ("rtsp://admin@cam/stream", "rtsp://admin@cam/stream"),  # a user name is no secret
        ("http://cam:8080/stream", "http://cam:8080/stream"),
        ("/dev/video0", "/dev/video0"),
    ],
)
def test_only_the_secret_part_is_redacted(text: str, shown: str) -> None:
    assert redact(text) == shown


def test_every_string_of_a_json_value_is_redacted() -> None:
    value = {"rig_file": {"camera": {"source": "rtsp://a:s3cret@h/x", "fps": 5}}, "list": ["x"]}
    assert redact_json(value) == {
        "rig_file": {"camera": {"source": "rtsp://a:***@h/x", "fps": 5}},
        "list": ["x"],
    }


def test_opencv_opens_the_url_with_its_password_and_shows_it_without() -> None:
    inline = OpenCVCameraConfig(source="rtsp://admin:s3cret@cam/stream")
    assert inline.opened() == "rtsp://admin:s3cret@cam/stream"
    assert "s3cret" not in repr(inline) + str(inline.model_dump()) + inline.model_dump_json()
    apart = OpenCVCameraConfig(source="rtsp://admin@cam:554/s?x=1", password="p@ss/w")
    assert apart.opened() == "rtsp://admin:p%40ss%2Fw@cam:554/s?x=1"
    assert apart.model_dump(mode="json")["password"] == "**********"
    assert OpenCVCameraConfig(source="2").opened() == 2 and OpenCVCameraConfig().opened() == 0
    with pytest.raises(ValueError, match="password needs a source URL that names the user"):
        OpenCVCameraConfig(source="/dev/video0", password="s3cret")
