"""Datasets that travel: runs as Parquet tables (transitions, frames), their videos, and a JSON
manifest.

The manifest carries the runs with their rigs and provenance, the feature names, the units, the
format version, each table's and video's SHA-256, so a dataset loads anywhere without Gyre's code
(as LeRobot's datasets do: one video per run beside the tables, a frame row's image at its
`video_pts`). Importing checks every field against the stored rows' schemas
(app.storage.records), remaps run ids, keeps provenance, is refused for a dataset already
imported, and is one transaction: a corrupt, foreign or invalid dataset imports nothing.
Format 1 (before videos) is read too.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any, BinaryIO, Literal

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    TypeAdapter,
    ValidationError,
    model_validator,
)
from sqlalchemy import JSON, Boolean, Float, Integer, String, event, insert, select
from sqlalchemy.orm import Session, SessionTransaction
from sqlalchemy.types import TypeEngine

from app.storage import transition_blocks
from app.storage.models import (
    Base,
    FrameRow,
    ImportedDataset,
    Run,
    TransitionRow,
    VideoRow,
    as_utc,
)
from app.storage.provenance import code_version
from app.storage.records import (
    MAX_ID,
    POSITIONS,
    Count,
    FrameRecord,
    LargeCount,
    RunRecord,
    TransitionRecord,
)
from app.storage.video import VideoError, probe_video
from app.storage.video_files import VideoUnavailable, run_video
from app.storage.video_layout import SUFFIX
from hardware.secrets import redact, redact_json

FORMAT = "gyre-dataset"
FORMAT_VERSION = 2  # 2: videos, and the frames' video_pts
READS_VERSIONS = (1, 2)
MANIFEST = "manifest.json"
# The directory of the importing server's videos that imported ones are copied into.
IMPORTED_VIDEOS = "imported"
UNITS = {
    "h, h_bar, start_h_bar, ball_x, ball_y, patch_x, patch_y": "px (camera image)",
    "t": "s (camera time of the frame)",
    "target_1, target_2": "servo notches (127 neutral, 180/254° each)",
    "cost": "servo notches per revolution (C(a1) = 5, C(a0) = 0)",
    "index": "revolution (transitions) or frame (frames) number within the run",
    "video_pts": "frame (frames): its place in the run's video, in loop periods (files.videos)",
    "started_at, ended_at": "ISO 8601 in UTC (a time without an offset is UTC)",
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
# The columns a table had in format 1.
FORMAT_1_SCHEMAS = {
    "transitions": TABLES["transitions"][1],
    "frames": TABLES["frames"][1].remove(TABLES["frames"][1].get_field_index("video_pts")),
}
# What a video entry copies of its row (the file's name and digest are the entry's own).
VIDEO_FIELDS = (
    "status",
    "codec",
    "frame_period_s",
    "lead_in_frames",
    "frames",
    "dropped_frames",
    "width_px",
    "height_px",
    "bytes",
)


class DatasetError(ValueError):
    """The dataset cannot be exported or imported; the message names the file and the field."""


class RunsNotFound(DatasetError):
    """Runs asked for in an export are not in the database."""


# A table's file: a plain name in the dataset's directory (no separator, no leading dot).
FILE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,127}")


def _file_name(name: str) -> str:
    if not FILE_NAME.fullmatch(name):
        raise ValueError("not a file name of the dataset's directory (letters, digits, _ . -)")
    return name


SHA256 = r"^[0-9a-f]{64}$"
# Far more than the runs of any lab (a run's record is a few kB): read into memory whole.
MAX_MANIFEST_BYTES = 64 * 2**20
RECORDS: dict[str, TypeAdapter[list[Any]]] = {
    "transitions": TypeAdapter(list[TransitionRecord]),
    "frames": TypeAdapter(list[FrameRecord]),
}


class FileEntry(BaseModel):
    model_config = ConfigDict(strict=True, extra="forbid")

    path: Annotated[str, AfterValidator(_file_name)]
    rows: LargeCount
    sha256: str = Field(pattern=SHA256)


Side = Annotated[int, Field(ge=1, le=2**16)]


class VideoEntry(BaseModel):
    """A run's video in the dataset: its file (which runs re-visioned from one share) and how
    its frames line up with the run's rows (app.storage.models.VideoRow)."""

    model_config = ConfigDict(strict=True, extra="forbid")

    run_id: Annotated[int, Field(ge=1, le=MAX_ID)]
    path: Annotated[str, AfterValidator(_file_name)]
    sha256: str = Field(pattern=SHA256)
    status: Literal["complete", "failed", "interrupted"]
    codec: str = Field(max_length=32)
    frame_period_s: Annotated[float, Field(gt=0, le=60, allow_inf_nan=False)]
    lead_in_frames: Count
    frames: Count
    dropped_frames: Count
    width_px: Side | None
    height_px: Side | None
    bytes: LargeCount


class Files(BaseModel):
    model_config = ConfigDict(strict=True, extra="forbid")

    transitions: FileEntry
    frames: FileEntry
    videos: list[VideoEntry] = Field(default_factory=list, max_length=100_000)

    @model_validator(mode="after")
    def _one_video_a_run(self) -> Files:
        ids = [video.run_id for video in self.videos]
        if len(set(ids)) != len(ids):
            raise ValueError(f"a run has two videos in {ids}")
        return self


class Manifest(BaseModel):
    """What an import reads of manifest.json; the rest (rigs, units, …) is for its readers."""

    model_config = ConfigDict(strict=True)

    format_version: Literal[READS_VERSIONS]
    dataset_id: str = Field(pattern=SHA256)
    runs: list[RunRecord] = Field(min_length=1)
    files: Files

    @model_validator(mode="after")
    def _distinct_runs(self) -> Manifest:
        ids = [run.id for run in self.runs]
        if len(set(ids)) != len(ids):
            raise ValueError(f"a run id appears twice in {ids}")
        strangers = sorted({video.run_id for video in self.files.videos} - set(ids))
        if strangers:
            raise ValueError(f"files.videos: runs {strangers} are not in the manifest's runs")
        return self


def export_dataset(
    session: Session, run_ids: Sequence[int], out: Path, video_dir: Path | None = None
) -> dict[str, Any]:
    """Write the runs' tables, their videos found in `video_dir` (a run whose video is not
    there goes without) and the manifest into `out`, a new or empty directory (nothing is
    overwritten and no link followed); return the manifest."""
    runs = stored_runs(session, run_ids)
    records = [_run_record(run) for run in runs]
    checked = [_checked(RunRecord, record, f"run {record['id']}") for record in records]
    make_empty_directory(out)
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
        with create_file(path) as handle:
            pq.write_table(pa.Table.from_pylist(rows, schema=schema), handle)
        files[name] = {"path": path.name, "rows": len(rows), "sha256": _sha256(path)}
    files["videos"] = [] if video_dir is None else _export_videos(session, runs, out, video_dir)
    manifest = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "exported_by": code_version(),
        "runs": records,
        "rigs": sorted({run.rig for run in runs}),
        "feature_names": sorted({name for run in runs for name in run.feature_names}),
        "units": UNITS,
        "files": files,
    }
    tables = {name: files[name]["sha256"] for name in TABLES}
    manifest["dataset_id"] = _dataset_id(checked, tables, files["videos"])
    with create_file(out / MANIFEST) as handle:
        handle.write(json.dumps(manifest, indent=2).encode())
    return manifest


def _export_videos(
    session: Session, runs: Sequence[Run], out: Path, video_dir: Path
) -> list[dict[str, Any]]:
    """Copy each run's video into the dataset (a file shared by several runs once); entries."""
    entries, copied = [], {}
    for run in runs:
        try:
            video, source = run_video(session, run.id, video_dir)
        except VideoUnavailable:
            continue
        if video.path not in copied:
            target = out / f"video-run-{run.id}{SUFFIX}"
            copy_file(source, target)
            copied[video.path] = {"path": target.name, "sha256": _sha256(target)}
        row = {field: getattr(video, field) for field in VIDEO_FIELDS}
        entries.append({"run_id": run.id, **copied[video.path], **row})
    return entries


def stored_runs(session: Session, run_ids: Sequence[int]) -> Sequence[Run]:
    """The runs, in id order; RunsNotFound naming the ids that are not stored."""
    runs = session.scalars(select(Run).where(Run.id.in_(run_ids)).order_by(Run.id)).all()
    missing = sorted(set(run_ids) - {run.id for run in runs})
    if missing:
        raise RunsNotFound(f"runs {missing} not found")
    return runs


def make_empty_directory(out: Path) -> None:
    """`out` made, or found empty: a link, a file or a directory with files in it is refused."""
    try:
        if out.is_symlink():
            raise DatasetError(f"{out} is a symbolic link; give a new or empty directory")
        if out.exists() and not out.is_dir():
            raise DatasetError(f"{out} exists and is not a directory; give a new or empty one")
        if out.is_dir() and any(out.iterdir()):
            raise DatasetError(f"{out} is not empty; give a new or empty directory")
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise DatasetError(f"cannot write into {out}: {error.strerror or error}") from None


def copy_file(source: Path, target: Path) -> None:
    """`source` copied to a new file `target` (create_file's)."""
    with source.open("rb") as reading, create_file(target) as writing:
        shutil.copyfileobj(reading, writing)


def create_file(path: Path) -> BinaryIO:
    """A new file: never one that exists, nor what a link there points to."""
    try:
        return path.open("xb")
    except OSError as error:
        raise DatasetError(f"cannot create {path}: {error.strerror or error}") from None


def import_dataset(session: Session, directory: Path, video_dir: Path) -> dict[int, int]:
    """Load a dataset into this database in the caller's transaction, its videos into
    `video_dir`/imported; {old run id: new id}.

    Everything is read and checked (the schemas of app.storage.records, the files inside the
    directory, their digests) before the first row is written. The dataset's id is computed
    from its content, whatever its manifest claims, so the same content imports once. A video
    copied is removed again if the import is refused or its transaction does not commit.
    """
    manifest = read_manifest(directory)
    for number, record in enumerate(manifest.runs):
        if record.status == "running":
            raise DatasetError(
                f"{MANIFEST}: runs.{number}.status: run {record.id} is still running; "
                "export it once it has ended"
            )
    entries = {name: getattr(manifest.files, name) for name in TABLES}
    tables = {
        name: _read_table(directory, name, entry, manifest.format_version)
        for name, entry in entries.items()
    }
    videos = manifest.files.videos
    sources = {
        video.path: _video_file(directory, number, video) for number, video in enumerate(videos)
    }
    dataset_id = _dataset_id(
        manifest.runs,
        {name: e.sha256 for name, e in entries.items()},
        [video.model_dump() for video in videos],
    )
    already = session.get(ImportedDataset, dataset_id) or session.get(
        ImportedDataset, manifest.dataset_id
    )
    if already is not None:
        raise DatasetError(
            f"dataset {dataset_id[:12]} was already imported as runs {already.run_ids}"
        )
    runs = {record.id: record for record in manifest.runs}
    for name, rows in tables.items():
        _check_rows_belong(entries[name].path, rows, runs)
    new_ids = {}
    for record in manifest.runs:
        values = record.model_dump(exclude={"id"})
        values["reason"] = None if record.reason is None else redact(record.reason)
        values["provenance"] = redact_json(record.provenance or {}) | {
            "imported_from": {"dataset_id": dataset_id, "run_id": record.id}
        }
        new_ids[record.id] = session.scalar(insert(Run).values(**values).returning(Run.id))
    for name, rows in tables.items():
        for row in rows:
            row["run_id"] = new_ids[row["run_id"]]
        if rows:
            session.execute(insert(TABLES[name][0]), rows)
    transition_blocks.seal_runs(session, new_ids.values())
    names = _copy_videos(session, sources, video_dir, f"{IMPORTED_VIDEOS}/{dataset_id[:16]}")
    for video in videos:
        row = video.model_dump(include=set(VIDEO_FIELDS))
        session.add(VideoRow(run_id=new_ids[video.run_id], path=names[video.path], **row))
    session.add(ImportedDataset(id=dataset_id, run_ids=list(new_ids.values())))
    return new_ids


def _video_file(directory: Path, number: int, video: VideoEntry) -> Path:
    """The entry's video, inside the dataset, as its digest says, and an H.264 MP4."""
    field = f"{MANIFEST}: files.videos.{number}.path"
    path = _dataset_file(directory, video.path, field)
    if not path.is_file():
        raise DatasetError(f"{field}: {video.path!r} is missing")
    try:
        if _sha256(path) != video.sha256:
            raise DatasetError(f"{video.path} is corrupt: its SHA-256 differs from the manifest's")
    except OSError as error:
        raise DatasetError(f"{video.path}: not readable ({error.strerror or error})") from None
    try:
        probe_video(path)
    except VideoError as error:
        raise DatasetError(f"{video.path}: not a Gyre video ({error})") from None
    return path


def _copy_videos(
    session: Session, sources: dict[str, Path], video_dir: Path, folder: str
) -> dict[str, str]:
    """Copy the dataset's videos into `video_dir`/`folder`, new files only; {dataset's name:
    the name a video row gives}. Nothing stays copied if one fails, nor unless the session's
    transaction commits (a failed commit, a database error, Ctrl-C): else every later import
    of the dataset would find its files there."""
    names, made = {}, []
    try:
        (video_dir / folder).mkdir(parents=True, exist_ok=True)
        for name, source in sources.items():
            target = video_dir / folder / name
            with source.open("rb") as reading, target.open("xb") as writing:
                made.append(target)
                shutil.copyfileobj(reading, writing)
            names[name] = f"{folder}/{name}"
    except BaseException as error:
        _remove(made)
        if not isinstance(error, OSError):
            raise
        raise DatasetError(
            f"cannot copy the videos into {video_dir / folder}: {error.strerror or error}"
        ) from None
    _remove_unless_committed(session, made)
    return names


def _remove_unless_committed(session: Session, paths: list[Path]) -> None:
    """Remove the files again when the session's transaction ends without committing (rolled
    back, or the session closed); never once it committed. (SQLAlchemy cannot drop a listener
    while it runs: these stay, settled, until the session goes.)"""
    state = {"committed": False, "settled": False}

    def on_commit(_session: Session) -> None:
        state["committed"] = True

    def on_end(_session: Session, transaction: SessionTransaction) -> None:
        if transaction.parent is None and not state["settled"]:  # not a savepoint's end
            state["settled"] = True
            if not state["committed"]:
                _remove(paths)

    event.listen(session, "after_commit", on_commit, once=True)
    event.listen(session, "after_transaction_end", on_end)


def _remove(paths: list[Path]) -> None:
    for path in paths:
        path.unlink(missing_ok=True)


def _check_rows_belong(file: str, rows: list[dict[str, Any]], runs: dict[int, RunRecord]) -> None:
    """Each row is of a run of the manifest, once per index, with that run's feature columns."""
    seen = set()
    for number, row in enumerate(rows):
        where = f"{file}: row {number}"
        run = runs.get(row["run_id"])
        if run is None:
            raise DatasetError(f"{where}: run_id: run {row['run_id']} is not in the manifest")
        key = (row["run_id"], row["index"])
        if key in seen:
            raise DatasetError(f"{where}: index: run {key[0]} has index {key[1]} twice")
        seen.add(key)
        for vector in ("start_features", "features"):
            if vector in row and len(row[vector]) != len(run.feature_names):
                raise DatasetError(
                    f"{where}: {vector}: {len(row[vector])} values, but run {run.id} "
                    f"records {len(run.feature_names)} (feature_names)"
                )


def read_manifest(directory: Path) -> Manifest:
    """The dataset's manifest, checked for format, version and every field an import reads."""
    path = _dataset_file(directory, MANIFEST, MANIFEST)
    try:
        size = path.stat().st_size
        text = path.read_text(encoding="utf-8") if size <= MAX_MANIFEST_BYTES else None
    except FileNotFoundError:
        raise DatasetError(f"{directory} is not a Gyre dataset: no {MANIFEST}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise DatasetError(
            f"{MANIFEST}: not readable ({getattr(error, 'strerror', None) or error})"
        ) from None
    if text is None:
        raise DatasetError(
            f"{MANIFEST}: {size} bytes, more than a manifest holds ({MAX_MANIFEST_BYTES})"
        )
    try:
        data = json.loads(text)
    except (ValueError, RecursionError) as error:
        raise DatasetError(f"{MANIFEST}: not readable JSON ({error})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise DatasetError(f"{MANIFEST}: format: not a Gyre dataset (format {found!r})")
    if data.get("format_version") not in READS_VERSIONS:
        raise DatasetError(
            f"{MANIFEST}: format_version: {data.get('format_version')!r}; "
            f"this Gyre reads versions {', '.join(map(str, READS_VERSIONS))}"
        )
    return _checked(Manifest, data, MANIFEST)


def _checked(schema: type[BaseModel] | TypeAdapter[Any], value: Any, where: str) -> Any:
    """`value` validated by the schema; DatasetError naming where and the fields otherwise."""
    adapter = schema if isinstance(schema, TypeAdapter) else TypeAdapter(schema)
    try:
        return adapter.validate_python(value)
    except ValidationError as error:
        raise DatasetError(f"{where}: {_problems(error)}") from None


def _problems(error: ValidationError, shown: int = 3) -> str:
    """The first problems, one line: `runs.0.kind: Input should be …`."""
    problems = error.errors(include_url=False, include_input=False)
    text = "; ".join(
        f"{'.'.join(map(str, problem['loc'])) or 'value'}: {problem['msg']}"
        for problem in problems[:shown]
    )
    more = len(problems) - shown
    return text + (f" (and {more} more)" if more > 0 else "")


def _dataset_file(directory: Path, name: str, field: str) -> Path:
    """The dataset's file `name`, its path resolved (links too) and required to lie inside the
    dataset's directory. The refusal reads the same whether or not a file exists there."""
    root = Path(directory).resolve()
    try:
        path = (root / name).resolve()
    except (OSError, RuntimeError):  # a loop of links
        path = root
    if path == root or not path.is_relative_to(root):
        raise DatasetError(f"{field}: {name!r} is not a file inside the dataset's directory")
    return path


def _read_table(directory: Path, name: str, entry: FileEntry, version: int) -> list[dict[str, Any]]:
    """The table's rows, checked against its digest, its schema (that of the dataset's format
    version) and its records' schema."""
    path = _dataset_file(directory, entry.path, f"{MANIFEST}: files.{name}.path")
    if not path.is_file():
        raise DatasetError(f"{MANIFEST}: files.{name}.path: {entry.path!r} is missing")
    try:
        if _sha256(path) != entry.sha256:
            raise DatasetError(f"{entry.path} is corrupt: its SHA-256 differs from the manifest's")
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as error:
        raise DatasetError(f"{entry.path}: not a readable Parquet file ({error})") from None
    expected = TABLES[name][1] if version == FORMAT_VERSION else FORMAT_1_SCHEMAS[name]
    if not table.schema.equals(expected):
        raise DatasetError(
            f"{entry.path}: columns {table.schema.names} of types {table.schema.types}, "
            f"expected {expected.names} of types {expected.types}"
        )
    if table.num_rows != entry.rows:
        raise DatasetError(f"{entry.path}: {table.num_rows} rows, the manifest says {entry.rows}")
    table = pa.table({column: _nan_as_null(table[column]) for column in table.column_names})
    try:
        rows = RECORDS[name].validate_python(table.to_pylist())
    except ValidationError as error:
        first = error.errors(include_url=False, include_input=False)[0]
        row, *field = first["loc"]
        raise DatasetError(
            f"{entry.path}: row {row}: {'.'.join(map(str, field)) or 'row'}: {first['msg']}"
        ) from None
    if name == "frames":
        _check_positions(entry.path, table)
    return rows


def _nan_as_null(column: pa.ChunkedArray) -> pa.Array:
    """NaN is "not measured", as null is (a dataset from elsewhere may write either): the
    column, or a list column's items, with every NaN made null."""
    array = column.combine_chunks()
    if pa.types.is_floating(array.type):
        return pc.if_else(pc.is_nan(array), pa.scalar(None, array.type), array)
    if pa.types.is_list(array.type) and pa.types.is_floating(array.type.value_type):
        items = _nan_as_null(pa.chunked_array([array.values]))
        return pa.ListArray.from_arrays(array.offsets, items, mask=array.is_null())
    return array


def _check_positions(file: str, table: pa.Table) -> None:
    """A frame's ball and patch: both coordinates measured, or neither (FrameOut's pairs)."""
    for x, y in POSITIONS:
        half = pc.xor(pc.is_null(table[x]), pc.is_null(table[y]))
        if pc.any(half).as_py():
            row = pc.index(half, True).as_py()
            raise DatasetError(f"{file}: row {row}: {x} and {y}: one is measured, the other not")


def _run_record(run: Run) -> dict[str, Any]:
    record = {field: getattr(run, field) for field in RUN_FIELDS}
    record["provenance"] = redact_json(record["provenance"])
    record["reason"] = None if record["reason"] is None else redact(record["reason"])
    for field in ("started_at", "ended_at"):
        record[field] = None if record[field] is None else as_utc(record[field]).isoformat()
    return record


def _dataset_id(
    runs: Sequence[RunRecord], tables: dict[str, str], videos: Sequence[dict[str, Any]]
) -> str:
    """A dataset's identity: its runs as checked, its tables' digests and its videos' (not when
    or by whom it was made, nor how its manifest spells a number)."""
    content: dict[str, Any] = {
        "runs": [run.model_dump(mode="json") for run in runs],
        "tables": tables,
    }
    if videos:  # a dataset without has the identity it had before videos
        content["videos"] = [
            {"run_id": video["run_id"], "sha256": video["sha256"]} for video in videos
        ]
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
