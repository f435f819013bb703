"""What the server knows of a run's video file without opening it: where it is, how it is
named, and what it holds. Kept apart from `video` so that the server, which encodes and decodes
in other processes, does not load PyAV to name a file."""

from __future__ import annotations

from pathlib import Path

CODEC_LABEL = "h264 yuv444p"  # what a reader needs: the stream's codec and pixel format
SUFFIX = ".mp4"
MEDIA_TYPE = "video/mp4"


def video_path(root: Path, name: str) -> Path:
    """The file a video row names, inside the video directory `root` (resolved, links too);
    ValueError for a name that leads out of it."""
    base = root.resolve()
    path = (base / name).resolve()
    if path == base or not path.is_relative_to(base):
        raise ValueError(f"video {name!r} is not a file inside {base}")
    return path
