"""The spill file: records the database would not take, kept on this machine's disk so that none
is lost, one JSON object a line, and loaded into a database again by `gyre import FILE`.

It lies beside an SQLite database file, and for any other database (PostgreSQL) in the data
directory of the server (`./data`, where the default SQLite database and the Docker volume are),
unless GYRE_RECORD_SPILL_DIR names another: the database is elsewhere, and may be the very thing
that fails. One file per database and rig, appended to and flushed to disk line by line.
"""

from __future__ import annotations

import json
import os
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sqlalchemy.engine import make_url

from app.storage.models import utc_now

FORMAT = "gyre-spill"
SUFFIX = ".spill.jsonl"


class SpillError(ValueError):
    """A spill file that cannot be loaded; the message names the file and its line."""


def spill_path(db_url: str, rig: str, data_dir: Path, directory: Path | None = None) -> Path:
    """Where the rig's records that this database rejects are kept: `DB-RIG.spill.jsonl`, beside
    an SQLite file, else in the data directory (a PostgreSQL server may be the thing failing)."""
    url = make_url(db_url)
    database = Path(url.database or "memory")
    if directory is None:
        in_file = url.get_backend_name() == "sqlite" and url.database not in (None, ":memory:")
        directory = database.parent if in_file else data_dir
    return (Path(directory) / f"{database.name}-{rig}{SUFFIX}").absolute()


def is_spill_file(path: Path) -> bool:
    return path.is_file() and path.name.endswith(SUFFIX)


class Spill:
    """Appends records (their JSON form) with why each was kept; `path` once anything is."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.kept = 0
        self._lock = threading.Lock()

    def keep(self, record: dict[str, Any], why: str) -> None:
        line = {"format": FORMAT, "kept_at": utc_now().isoformat(), "why": why, "record": record}
        text = json.dumps(line, default=_plain) + "\n"
        with self._lock:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with self.path.open("a", encoding="utf-8") as file:
                file.write(text)
                file.flush()
                os.fsync(file.fileno())
            self.kept += 1

    @property
    def holding(self) -> Path | None:
        """The file, once this server has spilled a record into it."""
        return self.path if self.kept else None


def mark_imported(path: Path) -> Path:
    """Rename an imported spill file (`….imported-TIME`), so that the next record the server
    spills starts a new file and no record is imported twice."""
    done = path.with_name(f"{path.name}.imported-{utc_now().strftime('%Y%m%dT%H%M%SZ')}")
    return path.rename(done)


def read_spill(path: Path, parse: Callable[[dict[str, Any]], Any]) -> list[Any]:
    """The records of a spill file in the order kept, each made by `parse` from its JSON form;
    SpillError naming the line that is not one."""
    records = []
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as error:
        raise SpillError(f"{path}: not readable ({error})") from None
    for number, text in enumerate(lines, start=1):
        if not text.strip():
            continue
        try:
            line = json.loads(text)
            if line.get("format") != FORMAT:
                raise ValueError(f"format {line.get('format')!r}, not {FORMAT!r}")
            records.append(parse(line["record"]))
        except (AttributeError, KeyError, TypeError, ValueError) as error:
            raise SpillError(f"{path}, line {number}: not a spilled record ({error})") from None
    return records


def _plain(value: Any) -> Any:
    """NumPy scalars (a target, a cost) as the Python numbers they hold."""
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON")
