"""Datasets that travel: runs as Parquet tables (transitions, frames) plus a JSON manifest.

The manifest carries the runs with their rigs and provenance, the feature names, the units, the
format version and each table's SHA-256, so a dataset loads anywhere without Gyre's code (as
LeRobot's datasets do). Importing remaps run ids, keeps provenance, is refused for a dataset
already imported, and is one transaction: a corrupt or foreign dataset imports nothing.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq
from sqlalchemy import JSON, Boolean, Float, Integer, String, insert, select
from sqlalchemy.orm import Session
from sqlalchemy.types import TypeEngine

from app.storage.models import Base, FrameRow, ImportedDataset, Run, TransitionRow
from app.storage.provenance import code_version

FORMAT = "gyre-dataset"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"
UNITS = {
    "h, h_bar, start_h_bar, ball_x, ball_y, patch_x, patch_y": "px (camera image)",
    "t": "s (camera time of the frame)",
    "target_1, target_2": "servo notches (127 neutral, 180/254° each)",
    "cost": "servo notches per revolution (C(a1) = 5, C(a0) = 0)",
    "index": "revolution (transitions) or frame (frames) number within the run",
}
RUN_FIELDS = (
    "id",
    "rig",
    "kind",
    "status",
    "schedule",
    "params",
    "alpha",
    "started_at",
    "ended_at",
    "revolutions_done",
    "revolutions_planned",
    "reason",
    "feature_names",
    "provenance",
)
# Each SQL column type as an Arrow type; the tables' only JSON columns are feature vectors.
ARROW_TYPES: tuple[tuple[type[TypeEngine], pa.DataType], ...] = (
    (Boolean, pa.bool_()),
    (Integer, pa.int64()),
    (Float, pa.float64()),
    (String, pa.string()),
    (JSON, pa.list_(pa.float64())),
)


def arrow_schema(row_type: type[Base]) -> pa.Schema:
    """The Parquet table of a row type: its columns in order, so the two cannot drift apart."""
    return pa.schema(
        [(column.key, _arrow_type(column.type)) for column in row_type.__table__.columns]
    )


def _arrow_type(sql_type: TypeEngine) -> pa.DataType:
    for sql, arrow in ARROW_TYPES:
        if isinstance(sql_type, sql):
            return arrow
    raise TypeError(f"no Parquet type for the column type {sql_type!r}")


TABLES = {
    "transitions": (TransitionRow, arrow_schema(TransitionRow)),
    "frames": (FrameRow, arrow_schema(FrameRow)),
}


class DatasetError(ValueError):
    """The dataset cannot be exported or imported; the message names what is wrong."""


def export_dataset(session: Session, run_ids: Sequence[int], out: Path) -> dict[str, Any]:
    """Write the runs' tables and manifest into the directory `out`; return the manifest."""
    runs = session.scalars(select(Run).where(Run.id.in_(run_ids)).order_by(Run.id)).all()
    missing = sorted(set(run_ids) - {run.id for run in runs})
    if missing:
        raise DatasetError(f"runs {missing} not found")
    out.mkdir(parents=True, exist_ok=True)
    files = {}
    for name, (row_type, schema) in TABLES.items():
        statement = (
            select(row_type)
            .where(row_type.run_id.in_(run_ids))
            .order_by(row_type.run_id, row_type.index)
        )
        rows = [
            {field: getattr(row, field) for field in schema.names}
            for row in session.scalars(statement)
        ]
        path = out / f"{name}.parquet"
        pq.write_table(pa.Table.from_pylist(rows, schema=schema), path)
        files[name] = {"path": path.name, "rows": len(rows), "sha256": _sha256(path)}
    manifest = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "exported_by": code_version(),
        "runs": [_run_record(run) for run in runs],
        "rigs": sorted({run.rig for run in runs}),
        "feature_names": sorted({name for run in runs for name in run.feature_names}),
        "units": UNITS,
        "files": files,
    }
    manifest["dataset_id"] = _dataset_id(manifest)
    (out / MANIFEST).write_text(json.dumps(manifest, indent=2))
    return manifest


def import_dataset(session: Session, directory: Path) -> dict[int, int]:
    """Load a dataset into this database in the caller's transaction; {old run id: new id}.

    Everything is read and checked before the first row is written.
    """
    manifest = read_manifest(directory)
    already = session.get(ImportedDataset, manifest["dataset_id"])
    if already is not None:
        raise DatasetError(
            f"dataset {manifest['dataset_id'][:12]} was already imported as runs {already.run_ids}"
        )
    tables = {name: _read_table(directory, manifest, name) for name in TABLES}
    new_ids = {}
    for record in manifest["runs"]:
        values = {field: record[field] for field in RUN_FIELDS if field != "id"}
        for field in ("started_at", "ended_at"):
            values[field] = None if values[field] is None else datetime.fromisoformat(values[field])
        provenance = values["provenance"] or {}
        values["provenance"] = provenance | {
            "imported_from": {"dataset_id": manifest["dataset_id"], "run_id": record["id"]}
        }
        new_ids[record["id"]] = session.scalar(insert(Run).values(**values).returning(Run.id))
    for name, table in tables.items():
        rows = table.to_pylist()
        unknown = {row["run_id"] for row in rows} - set(new_ids)
        if unknown:
            raise DatasetError(
                f"{name}.parquet has rows of runs {sorted(unknown)} that the manifest lacks"
            )
        for row in rows:
            row["run_id"] = new_ids[row["run_id"]]
            for vector in ("start_features", "features"):
                if vector in row:  # not measured is None, as the recorder stores it
                    row[vector] = [_finite_or_none(value) for value in row[vector]]
        if rows:
            session.execute(insert(TABLES[name][0]), rows)
    session.add(ImportedDataset(id=manifest["dataset_id"], run_ids=list(new_ids.values())))
    return new_ids


def _finite_or_none(value: float | None) -> float | None:
    return value if value is not None and math.isfinite(value) else None


def read_manifest(directory: Path) -> dict[str, Any]:
    """The dataset's manifest, checked for format, version and completeness."""
    path = Path(directory) / MANIFEST
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise DatasetError(f"{directory} is not a Gyre dataset: no {MANIFEST}") from None
    except (OSError, ValueError) as error:
        raise DatasetError(f"{path}: not readable JSON ({error})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise DatasetError(f"{path}: not a Gyre dataset (format {manifest.get('format')!r})")
    if manifest.get("format_version") != FORMAT_VERSION:
        raise DatasetError(
            f"{path}: format version {manifest.get('format_version')!r}; "
            f"this Gyre reads version {FORMAT_VERSION}"
        )
    for key in ("dataset_id", "runs", "files"):
        if key not in manifest:
            raise DatasetError(f"{path}: the manifest has no {key!r}")
    for record in manifest["runs"]:
        absent = [field for field in RUN_FIELDS if field not in record]
        if absent:
            raise DatasetError(f"{path}: run {record.get('id')!r} lacks {absent}")
    return manifest


def _read_table(directory: Path, manifest: dict[str, Any], name: str) -> pa.Table:
    entry = manifest["files"].get(name)
    if entry is None:
        raise DatasetError(f"the manifest lists no {name} table")
    path = Path(directory) / entry["path"]
    if not path.is_file():
        raise DatasetError(f"{path} is missing")
    if _sha256(path) != entry["sha256"]:
        raise DatasetError(f"{path} is corrupt: its SHA-256 differs from the manifest's")
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as error:
        raise DatasetError(f"{path}: not a readable Parquet file ({error})") from None
    expected = TABLES[name][1]
    if not table.schema.equals(expected):
        raise DatasetError(f"{path}: columns {table.schema.names}, expected {expected.names}")
    if table.num_rows != entry["rows"]:
        raise DatasetError(f"{path}: {table.num_rows} rows, the manifest says {entry['rows']}")
    return table


def _run_record(run: Run) -> dict[str, Any]:
    record = {field: getattr(run, field) for field in RUN_FIELDS}
    for field in ("started_at", "ended_at"):
        record[field] = None if record[field] is None else record[field].isoformat()
    return record


def _dataset_id(manifest: dict[str, Any]) -> str:
    """A dataset's identity: its runs and tables' contents (not when or by whom it was made)."""
    content = {"runs": manifest["runs"], "files": manifest["files"]}
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
