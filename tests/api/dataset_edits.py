"""Editing an exported dataset as a careless or hostile hand would: its manifest, its tables."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq


def read_manifest(directory: Path) -> dict[str, Any]:
    return json.loads((directory / "manifest.json").read_text())


def edit_manifest(directory: Path, change: Callable[[dict[str, Any]], None]) -> None:
    """Apply `change` to the manifest in place (NaN and ∞ written as JSON's NaN, Infinity)."""
    manifest = read_manifest(directory)
    change(manifest)
    (directory / "manifest.json").write_text(json.dumps(manifest))


def read_rows(directory: Path, table: str) -> list[dict[str, Any]]:
    return pq.read_table(directory / f"{table}.parquet").to_pylist()


def rewrite_table(directory: Path, table: str, rows: list[dict[str, Any]]) -> None:
    """Write the table's rows with its schema, and the manifest's digest and count to match, so
    that what an import checks is the rows themselves."""
    path = directory / f"{table}.parquet"
    pq.write_table(pa.Table.from_pylist(rows, schema=pq.read_schema(path)), path)

    def match(manifest: dict[str, Any]) -> None:
        entry = manifest["files"][table]
        entry["sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
        entry["rows"] = len(rows)

    edit_manifest(directory, match)
