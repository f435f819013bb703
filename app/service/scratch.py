"""Files for a user: in a scratch folder that goes with the file, or removed if making fails."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def scratch_file(prefix: str, name: str) -> Iterator[Path]:
    """The path of a file `name` to make in a new scratch folder; the caller `discard`s it once
    sent. If the block fails, the folder goes at once: nothing is left behind."""
    path = Path(tempfile.mkdtemp(prefix=prefix)) / name
    try:
        yield path
    except BaseException:
        discard(path)
        raise


@contextmanager
def removed_on_failure(path: Path) -> Iterator[Path]:
    """`path`, removed if the block fails: a part of a file would make the retry refuse."""
    try:
        yield path
    except BaseException:
        path.unlink(missing_ok=True)
        raise


def discard(path: Path) -> None:
    """Remove a file made by `scratch_file`, with its scratch folder."""
    shutil.rmtree(path.parent, ignore_errors=True)
