"""Files made to be sent once: each in a scratch folder of its own, which goes with it."""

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


def discard(path: Path) -> None:
    """Remove a file made by `scratch_file`, with its scratch folder."""
    shutil.rmtree(path.parent, ignore_errors=True)
