"""Transitions as columns (app.storage.transition_blocks): a fit reads from the blocks exactly
what the rows hold, whoever wrote them and whatever happened to them since; migration 0011
converts an existing database and back. On SQLite, and on PostgreSQL when
GYRE_TEST_POSTGRES_URL is set."""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from alembic import command
from sqlalchemy import delete, event, func, inspect, select

from app.storage import transition_blocks
from app.storage.datasets import DatasetError, export_dataset, import_dataset
from app.storage.db import make_engine, make_session_factory
from app.storage.migrate import alembic_config, upgrade
from app.storage.models import Run, TransitionBlock, TransitionRow, utc_now
from app.storage.provenance import transitions_digest
from app.storage.queries import transition_set
from app.storage.recorder import RevolutionRows, RunEnded, import_spill
from app.storage.run_deletion import delete_run
from app.storage.spill import Spill
from app.vision.features import FEATURE_NAMES
from tests.api.dataset_edits import read_rows, rewrite_table
from tests.storage.postgres import postgres_url

BLOCK = 8  # small blocks, so that a few dozen revolutions span several
FEATURES = ("h_bar", "phase")


@pytest.fixture(params=["sqlite", "postgresql"])
def url(request, tmp_path: Path) -> str:
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'gyre.db'}"
    url = postgres_url("gyre_blocks_test")  # outlives the test: emptied first
    command.downgrade(alembic_config(url), "base")
    return url


@pytest.fixture
def factory(url: str, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setattr(transition_blocks, "BLOCK_TRANSITIONS", BLOCK)
    upgrade(url)
    engine = make_engine(url)
    yield make_session_factory(engine)
    engine.dispose()


def transition(index: int) -> dict:
    """A recorded revolution's transition; every fifth one is invalid, its phase not measured."""
    h0, h1 = 10.0 + (index * 7) % 19, 10.0 + ((index + 1) * 7) % 19
    phase = [None, None] if index % 5 == 3 else [math.cos(index), math.sin(index)]
    return {
        "action": "a1" if index % 3 else "a0",
        "cost": 5.0 if index % 3 else 0.0,
        "start_h_bar": h0,
        "h_bar": h1,
        "start_features": [h0, 0.5, *phase, 0.1 * index, float(index % 2)],
        "features": [h1, 0.5, *phase, 0.1 * index, float((index + 1) % 2)],
        "valid": index % 5 != 3,
    }


def revolution(run_id: int, index: int) -> RevolutionRows:
    frame = {
        "index": index,
        "revolution": index,
        "t": 0.09 * index,
        "h": 20.0,
        "ball_x": 1.0,
        "ball_y": 2.0,
        "patch_x": 3.0,
        "patch_y": 4.0,
        "ok": True,
        "target_1": 127,
        "target_2": 127,
    }
    return RevolutionRows(run_id, index, (frame,), transition(index))


def record(factory, indices, end: bool = True) -> int:
    """A run recorded as the recorder writes it: a transaction per revolution, then its end."""
    with factory.begin() as session:
        run = Run(kind="exploration", status="running", params={})
        session.add(run)
        session.flush()
        run_id = run.id
    for index in indices:
        with factory.begin() as session:
            revolution(run_id, index).write(session)
    if end:
        with factory.begin() as session:
            RunEnded(run_id, "completed", None, utc_now()).write(session)
    return run_id


def blocks(factory, run_id: int) -> list[tuple[int, int]]:
    with factory() as session:
        rows = session.execute(
            select(TransitionBlock.first_index, TransitionBlock.count)
            .where(TransitionBlock.run_id == run_id)
            .order_by(TransitionBlock.first_index)
        )
        return [tuple(row) for row in rows]


def read(factory, run_ids, up_to=None):
    with factory() as session:
        return transition_set(session, run_ids, FEATURES, up_to)


def read_from_rows(factory, run_ids, up_to=None):
    """What the rows alone hold: the same read with the blocks gone (rolled back after)."""
    with factory() as session:
        session.execute(delete(TransitionBlock))
        read = transition_set(session, run_ids, FEATURES, up_to)
        session.rollback()
        return read


def assert_same(left, right) -> None:
    for name in ("start", "action", "features", "cost", "run", "index", "valid"):
        np.testing.assert_array_equal(getattr(left, name), getattr(right, name), err_msg=name)
    assert transitions_digest(left) == transitions_digest(right)


def test_a_recorded_run_is_sealed_in_blocks_that_read_as_its_rows(factory):
    run_id = record(factory, range(30))
    assert blocks(factory, run_id) == [(0, 8), (8, 8), (16, 8), (24, 6)]
    from_blocks = read(factory, [run_id])
    assert from_blocks.index.tolist() == list(range(30))
    assert np.isnan(from_blocks.start[3, 1:]).all()  # a phase not measured reads NaN
    assert from_blocks.n_features == 3
    assert_same(from_blocks, read_from_rows(factory, [run_id]))


def test_a_run_still_recording_is_read_from_its_blocks_and_its_unsealed_rows(factory):
    run_id = record(factory, range(21), end=False)
    assert blocks(factory, run_id) == [(0, 8), (8, 8)]
    for up_to in (None, 5, 17, 20):
        limit = None if up_to is None else {run_id: up_to}
        got = read(factory, [run_id], limit)
        assert got.index.tolist() == list(range(21 if up_to is None else up_to + 1))
        assert_same(got, read_from_rows(factory, [run_id], limit))


def test_a_revolution_imported_into_a_sealed_block_seals_it_again(factory, tmp_path):
    """A revolution the database once rejected comes back from the spill file after its run
    ended, into a block sealed without it: the import seals that block again."""
    run_id = record(factory, [i for i in range(20) if i != 5])
    assert blocks(factory, run_id) == [(0, 7), (8, 8), (16, 4)]
    spill = Spill(tmp_path / "spill.jsonl")
    spill.keep(revolution(run_id, 5).to_json(), "rejected")
    with factory.begin() as session:
        assert import_spill(session, spill.path) == (1, 0)
    assert blocks(factory, run_id) == [(0, 8), (8, 8), (16, 4)]
    assert read(factory, [run_id]).index.tolist() == list(range(20))
    assert_same(read(factory, [run_id]), read_from_rows(factory, [run_id]))


def test_a_block_that_no_longer_matches_its_rows_is_read_from_the_rows(factory):
    """A row written into a sealed block by something that does not seal (an older server):
    the fit reads the rows there, never the stale block."""
    run_id = record(factory, [i for i in range(20) if i != 5])
    with factory.begin() as session:
        session.execute(
            TransitionRow.__table__.insert().values(run_id=run_id, index=5, **transition(5))
        )
    assert blocks(factory, run_id) == [(0, 7), (8, 8), (16, 4)]
    assert read(factory, [run_id]).index.tolist() == list(range(20))
    assert_same(read(factory, [run_id]), read_from_rows(factory, [run_id]))


def test_transitions_written_without_blocks_are_read_from_the_rows(factory):
    with factory.begin() as session:
        run = Run(kind="exploration", status="completed", params={})
        session.add(run)
        session.flush()
        session.add_all(TransitionRow(run_id=run.id, index=i, **transition(i)) for i in range(12))
        run_id = run.id
    assert blocks(factory, run_id) == []
    assert read(factory, [run_id]).index.tolist() == list(range(12))


def test_runs_are_read_in_order_and_a_deleted_runs_blocks_go_with_it(factory, tmp_path):
    first, second = record(factory, range(10)), record(factory, range(17))
    both = read(factory, [second, first])
    assert both.run.tolist() == [first] * 10 + [second] * 17
    with factory.begin() as session:
        delete_run(session, first, tmp_path)
    assert blocks(factory, first) == []
    assert_same(read(factory, [second]), read_from_rows(factory, [second]))


def test_an_imported_dataset_is_sealed(factory, tmp_path):
    run_id = record(factory, range(19))
    with factory() as session:
        export_dataset(session, [run_id], tmp_path / "dataset")
    with factory.begin() as session:
        new_id = import_dataset(session, tmp_path / "dataset", tmp_path / "videos")[run_id]
    assert blocks(factory, new_id) == [(0, 8), (8, 8), (16, 3)]
    original, imported = read(factory, [run_id]), read(factory, [new_id])
    np.testing.assert_array_equal(original.start, imported.start)
    np.testing.assert_array_equal(original.features, imported.features)
    assert imported.run.tolist() == [new_id] * 19


@contextmanager
def statement_budget(factory, most: int) -> Iterator[None]:
    """Fail the statement after the `most`-th: work per block up to an index far away would
    otherwise go on for ages rather than fail."""
    engine, count = factory.kw["bind"], itertools.count(1)

    def spend(*_) -> None:
        if next(count) > most:
            raise AssertionError(f"more than {most} statements")

    event.listen(engine, "before_cursor_execute", spend)
    try:
        yield
    finally:
        event.remove(engine, "before_cursor_execute", spend)


FAR = 2**31 - 1  # the largest index a PostgreSQL integer column holds


def test_a_dataset_with_one_index_mistyped_far_away_seals_only_the_blocks_that_hold_rows(
    factory, tmp_path
):
    """An import writes in one transaction, holding the database's write lock: its blocks cost
    what its rows do, not a block's work for every block up to its largest index."""
    run_id = record(factory, range(19))
    with factory() as session:
        export_dataset(session, [run_id], tmp_path / "dataset")
    rows = read_rows(tmp_path / "dataset", "transitions")
    rows[-1]["index"] = FAR
    rewrite_table(tmp_path / "dataset", "transitions", rows)
    with statement_budget(factory, 50), factory.begin() as session:
        new_id = import_dataset(session, tmp_path / "dataset", tmp_path / "videos")[run_id]
    assert blocks(factory, new_id) == [(0, 8), (8, 8), (16, 2), (FAR - FAR % BLOCK, 1)]
    assert read(factory, [new_id]).index.tolist() == [*range(18), FAR]
    assert_same(read(factory, [new_id]), read_from_rows(factory, [new_id]))


def test_an_index_past_what_every_database_stores_is_refused_naming_it(factory, tmp_path):
    """2⁵³ − 1 fits SQLite's integer, not PostgreSQL's: refused alike on both, before a row is
    written, rather than a database error at the insert."""
    run_id = record(factory, range(19))
    with factory() as session:
        export_dataset(session, [run_id], tmp_path / "dataset")
    rows = read_rows(tmp_path / "dataset", "transitions")
    rows[-1]["index"] = 2**53 - 1
    rewrite_table(tmp_path / "dataset", "transitions", rows)
    with factory.begin() as session, pytest.raises(DatasetError) as refused:
        import_dataset(session, tmp_path / "dataset", tmp_path / "videos")
    assert "transitions.parquet: row 18: index: " in str(refused.value)
    assert "less than or equal to 2147483647" in str(refused.value)
    with factory() as session:
        assert session.scalars(select(Run.id)).all() == [run_id]


def test_migration_0011_seals_what_was_stored_and_downgrades_to_the_rows(url, monkeypatch):
    monkeypatch.setattr(transition_blocks, "BLOCK_TRANSITIONS", BLOCK)
    config = alembic_config(url)
    command.upgrade(config, "0010")
    engine = make_engine(url)
    factory = make_session_factory(engine)
    transitions = TransitionRow.__table__
    with factory.begin() as session:
        runs = session.execute(
            Run.__table__.insert().returning(Run.id),
            [
                {"rig": "sim", "kind": "exploration", "status": status, "params": {}, **names}
                for status, names in (
                    ("completed", {"feature_names": list(FEATURE_NAMES)}),
                    ("aborted", {"feature_names": list(FEATURE_NAMES)}),
                )
            ],
        ).scalars()
        run_ids = list(runs)
        rows = [
            {"run_id": run_id, "index": i, **transition(i)}
            for run_id, n in zip(run_ids, (20, 5), strict=True)
            for i in range(n)
        ]
        session.execute(transitions.insert(), rows)
    upgrade(url)
    assert blocks(factory, run_ids[0]) == [(0, 8), (8, 8), (16, 4)]
    assert blocks(factory, run_ids[1]) == [(0, 5)]
    got = read(factory, run_ids)
    assert got.index.tolist() == list(range(20)) + list(range(5))
    expected_phase = [row["start_features"][2] for row in rows]
    np.testing.assert_array_equal(
        got.start[:, 1], [np.nan if v is None else v for v in expected_phase]
    )
    command.downgrade(config, "0010")
    assert "transition_blocks" not in inspect(engine).get_table_names()
    with factory() as session:
        assert session.scalar(select(func.count()).select_from(transitions)) == 25
    upgrade(url)
    assert blocks(factory, run_ids[0]) == [(0, 8), (8, 8), (16, 4)]
    engine.dispose()
