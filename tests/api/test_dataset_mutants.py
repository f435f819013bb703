"""A real export mutated field by field, type by type, path by path and number by number: each
mutant is refused or imported intact, and the API still answers every client afterwards."""

from __future__ import annotations

import math
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from app.storage.datasets import RUN_FIELDS, DatasetError, import_dataset
from hardware.secrets import redact_json
from tests.api.dataset_edits import edit_manifest, read_manifest, read_rows, rewrite_table
from tests.api.utils import explore
from tests.video_frames import finished_video

pytestmark = pytest.mark.video  # the test's servers keep their videos


@dataclass(frozen=True)
class Mutation:
    """A change to a dataset's directory, shown by what it does when Hypothesis reports it."""

    what: str
    apply: Callable[[Path], None]

    def __repr__(self) -> str:
        return self.what


JSON = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats()
    | st.text(max_size=250),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner),
    max_leaves=6,
)
TELLING = st.sampled_from(
    [
        *("bogus", "a9", "h_bar", "", "running", "completed", "2026-01-01T00:00:00"),
        *(math.inf, -1, 0, 1.5, 2**63, ["h_bar"], ["h_bar", "h_std"], {}, [], {"a": math.nan}),
        "../frames.parquet",
    ]
)
VALUES = TELLING | JSON
TOP_LEVEL = ("format", "format_version", "dataset_id", "runs", "files")
FILE_FIELDS = ("path", "rows", "sha256")
VIDEO_FIELDS = (
    "run_id",
    "path",
    "sha256",
    "status",
    "frame_period_s",
    "lead_in_frames",
    "width_px",
)
# A value of each Parquet column type (None too: every column is nullable in the file).
CELLS = {
    pa.int64(): st.integers(min_value=-(2**63), max_value=2**63 - 1),
    pa.float64(): st.floats(),
    pa.string(): st.text(max_size=10) | st.sampled_from(["a0", "a1", "a9"]),
    pa.bool_(): st.booleans(),
    pa.list_(pa.float64()): st.lists(st.floats() | st.none(), max_size=8),
}

COLUMNS = {
    "transitions": ("run_id", "index", "action", "cost", "start_h_bar", "h_bar", "features"),
    "frames": ("run_id", "index", "revolution", "t", "h", "ball_x", "ok", "target_1"),
}
COLUMN_TYPES = {
    "run_id": pa.int64(),
    "index": pa.int64(),
    "revolution": pa.int64(),
    "target_1": pa.int64(),
    "action": pa.string(),
    "ok": pa.bool_(),
    "features": pa.list_(pa.float64()),
}


DROP = object()  # a set_in value: delete the key


def set_in(keys: tuple[Any, ...], value: Any) -> Mutation:
    def mutate(directory: Path) -> None:
        def change(manifest: dict[str, Any]) -> None:
            *path, last = keys
            target = manifest
            for key in path:
                target = target[key]
            if value is DROP:
                del target[last]
            else:
                target[last] = value

        edit_manifest(directory, change)

    shown = "del" if value is DROP else f"= {value!r}"
    return Mutation(f"manifest{''.join(f'[{key!r}]' for key in keys)} {shown}", mutate)


@st.composite
def manifest_mutations(draw) -> Mutation:
    """A field of a run, of a file entry or of the manifest set to another value or type, or
    dropped."""
    value = draw(VALUES | st.just(DROP))
    place = draw(st.sampled_from(["run", "file", "top"]))
    if place == "run":
        keys = ("runs", draw(st.integers(0, 1)), draw(st.sampled_from(RUN_FIELDS)))
    elif place == "file":
        table = draw(st.sampled_from(["transitions", "frames", "videos"]))
        if table == "videos":
            keys = ("files", "videos", draw(st.integers(0, 1)), draw(st.sampled_from(VIDEO_FIELDS)))
        else:
            keys = ("files", table, draw(st.sampled_from(FILE_FIELDS)))
    else:
        keys = (draw(st.sampled_from(TOP_LEVEL)),)
    return set_in(keys, value)


@st.composite
def path_mutations(draw) -> Mutation:
    """A table's or a video's path pointing elsewhere: out of the dataset, through a link, or at
    another of its files; to a file that exists or to none."""
    table = draw(st.sampled_from(["transitions", "frames", "video"]))
    exists = draw(st.booleans())
    way = draw(st.sampled_from(["absolute", "parent", "link", "other", "subdirectory"]))

    def mutate(directory: Path) -> None:
        keys = ("files", "videos", 0, "path") if table == "video" else ("files", table, "path")
        own = read_manifest(directory)["files"]["videos"][0]["path"] if table == "video" else None
        outside = directory.parent / "outside.parquet"
        if exists:
            shutil.copy(directory / (own or f"{table}.parquet"), outside)
        path = {
            "absolute": str(outside),
            "parent": "../outside.parquet",
            "link": "link.parquet",
            "other": "frames.parquet" if table == "transitions" else "transitions.parquet",
            "subdirectory": "sub/../frames.parquet",
        }[way]
        if way == "link":
            (directory / path).symlink_to(outside)
        set_in(keys, path).apply(directory)

    return Mutation(f"{table} path {way}, to a file that exists: {exists}", mutate)


@st.composite
def cell_mutations(draw) -> Mutation:
    """One number (or string, or flag) of a table replaced by another of the column's type, or
    by null; the digest is made to match, so that the import checks the value itself."""
    table = draw(st.sampled_from(["transitions", "frames"]))
    row = draw(st.integers(0, 39))
    column = draw(st.sampled_from(COLUMNS[table]))
    value = draw(CELLS[COLUMN_TYPES.get(column, pa.float64())] | st.none())

    def mutate(directory: Path) -> None:
        rows = read_rows(directory, table)
        rows[row][column] = value
        rewrite_table(directory, table, rows)

    return Mutation(f"{table}[{row}][{column!r}] = {value!r}", mutate)


MUTATIONS = manifest_mutations() | path_mutations() | cell_mutations()


@pytest.fixture
def export_dir(client: TestClient, tmp_path: Path) -> Path:
    run_ids = [explore(client, plan)["id"] for plan in ("a1*12,a0*10", "a1*6,a0*6,a1*6")]
    for run_id in run_ids:  # so that the download carries both videos
        finished_video(client, run_id)
    response = client.get("/api/datasets", params={"run_ids": ",".join(map(str, run_ids))})
    archive = tmp_path / "dataset.zip"
    archive.write_bytes(response.content)
    shutil.unpack_archive(archive, tmp_path)
    return tmp_path / "gyre-dataset"


def measured(value: Any) -> Any:
    """As the API answers a value read from a dataset: NaN is not measured (null)."""
    if isinstance(value, list):
        return [measured(item) for item in value]
    return None if isinstance(value, float) and math.isnan(value) else value


def assert_intact(client: TestClient, directory: Path, new_ids: dict[int, int]) -> None:
    """Every run, transition and frame of the mutant reads back through the API as it was."""
    manifest = read_manifest(directory)
    tables = {name: read_rows(directory, name) for name in ("transitions", "frames")}
    for record in manifest["runs"]:
        run = client.get(f"/api/runs/{new_ids[record['id']]}").json()
        for field in set(RUN_FIELDS) - {"id", "started_at", "ended_at", "provenance", "reason"}:
            assert run[field] == measured(record[field]), field
        assert run["reason"] == redact_json(record["reason"])  # a URL's password reads ***
        imported_from = run["provenance"].pop("imported_from")
        assert imported_from["run_id"] == record["id"]
        assert run["provenance"] == redact_json(record["provenance"] or {})
        transitions = client.get(f"/api/runs/{run['id']}/transitions?limit=10000").json()
        expected = [row for row in tables["transitions"] if row["run_id"] == record["id"]]
        in_order = sorted(expected, key=lambda r: r["index"])
        for got, row in zip(transitions["items"], in_order, strict=True):
            assert got == {key: measured(value) for key, value in row.items() if key != "run_id"}
        frames = client.get(f"/api/runs/{run['id']}/frames?limit=5000").json()
        expected = [row for row in tables["frames"] if row["run_id"] == record["id"]]
        assert [(frame["t"], frame["video_pts"]) for frame in frames["items"]] == [
            (row["t"], row["video_pts"]) for row in sorted(expected, key=lambda r: r["index"])
        ]
        videos = [v for v in manifest["files"]["videos"] if v["run_id"] == record["id"]]
        video = client.get(f"/api/runs/{run['id']}/video")
        if videos:  # imported with its run: served, byte for byte
            assert video.content == (directory / videos[0]["path"]).read_bytes()
        else:
            assert video.status_code == 404


@settings(
    max_examples=120,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(mutation=MUTATIONS)
def test_every_mutant_of_an_export_is_refused_or_imported_intact(
    client: TestClient, export_dir: Path, mutation: Mutation
) -> None:
    with tempfile.TemporaryDirectory() as scratch:
        directory = Path(scratch) / "dataset"
        shutil.copytree(export_dir, directory)
        mutation.apply(directory)
        with client.app.state.session_factory() as session:
            try:
                new_ids = import_dataset(session, directory, client.app.state.settings.video_dir)
                session.commit()
            except DatasetError as error:
                session.rollback()
                event(f"refused: {str(error).split(':')[0].split()[0]}")
                new_ids = None
        runs = client.get("/api/runs")
        assert runs.status_code == 200, runs.text
        if new_ids is not None:
            event("imported")
            assert_intact(client, directory, new_ids)
