"""A fit's transitions as columns: each run's transitions in blocks of BLOCK_TRANSITIONS, one
array per column, written beside the rows by everything that writes them and read by fits.

Reading 10⁶ rows costs seconds of per-row work in the driver and in Python, whatever the
columns' types; reading a thousand blocks costs milliseconds (benchmarks/fit_scale.py). The rows
stay the record and the blocks are derived from them, so a block is only used while it matches
them: transitions are only ever inserted (never updated, and deleted only with their run, its
blocks first), so a block whose `count` equals the number of rows in its index range holds
exactly those rows. The reader checks that for every block and reads whatever no matching block
covers (a run still recording, rows written where nothing seals) from the rows themselves.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from sqlalchemy import Connection, LargeBinary, Row, delete, func, insert, or_, select
from sqlalchemy.orm import Session

from app.control.programs import ACTION_NAMES
from app.storage.models import Run, TransitionBlock, TransitionRow

# Transitions per block: the recorder seals one every 1024 revolutions (about 12 minutes of rig
# time) from rows it reads back, a few milliseconds of its thread's time; 10⁶ transitions are a
# thousand blocks.
BLOCK_TRANSITIONS = 1024
# Blocks fetched at a time: a fit holds the columns it asked for, not every block's.
BLOCKS_PER_FETCH = 64
INDEX, ACTION, FLOAT, VALID = np.dtype("<i8"), np.dtype("i1"), np.dtype("<f8"), np.dtype("?")

Database = Connection | Session
Columns = dict[str, np.ndarray]


def first_of(index: int) -> int:
    """The first index of the block that holds transition `index`."""
    return index - index % BLOCK_TRANSITIONS


def after_insert(db: Database, run_id: int, index: int) -> None:
    """Seal the block of a transition just recorded once the block is full."""
    if (index + 1) % BLOCK_TRANSITIONS == 0:
        seal(db, run_id, first_of(index), first_of(index) + BLOCK_TRANSITIONS - 1)


def seal_tail(db: Database, run_id: int) -> None:
    """Seal the block of the run's last transition (the run ended; a full block is resealed)."""
    last = db.scalar(select(func.max(TransitionRow.index)).where(TransitionRow.run_id == run_id))
    if last is not None:
        seal(db, run_id, first_of(last), last)


def seal_runs(db: Database, run_ids: Iterable[int]) -> None:
    """Seal every block of the runs anew (imported, migrated, or with revolutions re-imported)."""
    for run_id in run_ids:
        last = db.scalar(
            select(func.max(TransitionRow.index)).where(TransitionRow.run_id == run_id)
        )
        db.execute(delete(TransitionBlock).where(TransitionBlock.run_id == run_id))
        if last is not None:
            seal(db, run_id, 0, last)


def seal(db: Database, run_id: int, first: int, last: int) -> None:
    """Write the blocks of the run's rows with indices in [first_of(first), last] from the rows,
    replacing those blocks. Only the blocks that hold rows are visited, so that the work is the
    rows' however far apart their indices lie (one mistyped index of an imported dataset)."""
    d = len(db.scalar(select(Run.feature_names).where(Run.id == run_id)))
    start = first_of(first)
    db.execute(
        delete(TransitionBlock).where(
            TransitionBlock.run_id == run_id, TransitionBlock.first_index.between(start, last)
        )
    )
    in_range = (TransitionRow.run_id == run_id, TransitionRow.index.between(start, last))
    block_of = (TransitionRow.index - TransitionRow.index % BLOCK_TRANSITIONS).label("block")
    for block in db.scalars(select(block_of).where(*in_range).distinct().order_by(block_of)).all():
        rows = db.execute(
            select(
                TransitionRow.index,
                TransitionRow.action,
                TransitionRow.cost,
                TransitionRow.valid,
                TransitionRow.start_features,
                TransitionRow.features,
            )
            .where(
                TransitionRow.run_id == run_id,
                TransitionRow.index.between(block, min(last, block + BLOCK_TRANSITIONS - 1)),
            )
            .order_by(TransitionRow.index)
        ).all()
        db.execute(insert(TransitionBlock), _encoded(run_id, rows, d))


def _encoded(run_id: int, rows: Sequence[Row], d: int) -> dict[str, Any]:
    """A block's values from its rows, the feature vectors column after column, so that a fit
    reads only the columns it asks for; a feature not measured (None), or a column a short
    vector lacks, is NaN, as the rows read."""

    def vectors(column: str) -> bytes:
        values = [(list(getattr(row, column)) + [None] * d)[:d] for row in rows]
        return np.array(values, dtype=float).reshape(-1, d).T.astype(FLOAT).tobytes()

    return {
        "run_id": run_id,
        "first_index": first_of(rows[0].index),
        "count": len(rows),
        "n_features": d,
        "index": np.array([row.index for row in rows], dtype=INDEX).tobytes(),
        "action": np.array([ACTION_NAMES.index(row.action) for row in rows], ACTION).tobytes(),
        "cost": np.array([row.cost for row in rows], dtype=FLOAT).tobytes(),
        "valid": np.array([row.valid for row in rows], dtype=VALID).tobytes(),
        "start_features": vectors("start_features"),
        "features": vectors("features"),
    }


def read_run(session: Session, run_id: int, positions: list[int], last: int | None) -> Columns:
    """The run's transitions with index ≤ `last` (all for None), in index order, as TransitionSet
    columns with the feature columns at `positions` of the run's vectors: from the blocks that
    match the rows, and from the rows where none does."""
    in_range = (
        select(func.count())
        .where(
            TransitionRow.run_id == TransitionBlock.run_id,
            # (the block's last index in one sum: first_index + BLOCK_TRANSITIONS overflows a
            # PostgreSQL integer for the last block it holds)
            TransitionRow.index.between(
                TransitionBlock.first_index, TransitionBlock.first_index + (BLOCK_TRANSITIONS - 1)
            ),
        )
        .scalar_subquery()
    )
    statement = (
        select(
            TransitionBlock.first_index,
            TransitionBlock.count,
            TransitionBlock.index,
            TransitionBlock.action,
            TransitionBlock.cost,
            TransitionBlock.valid,
            *(_feature_column(TransitionBlock.start_features, p) for p in positions),
            *(_feature_column(TransitionBlock.features, p) for p in positions),
        )
        .where(TransitionBlock.run_id == run_id, TransitionBlock.count == in_range)
        .order_by(TransitionBlock.first_index)
        .execution_options(yield_per=BLOCKS_PER_FETCH)
    )
    if last is not None:
        statement = statement.where(TransitionBlock.first_index <= last)
    parts, covered = [], []
    for block in session.execute(statement):
        parts.append(_decoded(run_id, block, len(positions), last))
        covered.append(block.first_index)
    parts.append(_rows(session, run_id, positions, last, covered))
    columns = {name: np.concatenate([part[name] for part in parts]) for name in parts[0]}
    if np.all(np.diff(columns["index"]) > 0):
        return columns
    order = np.argsort(columns["index"], kind="stable")  # rows between or before blocks
    return {name: array[order] for name, array in columns.items()}


def _feature_column(vectors: Any, position: int) -> Any:
    """The bytes of one feature column of a block's vectors, cut out by the database."""
    size = TransitionBlock.count * FLOAT.itemsize
    return func.substr(vectors, 1 + position * size, size, type_=LargeBinary)


def _decoded(run_id: int, block: Row, d: int, last: int | None) -> Columns:
    """A block's row (first_index, count, index, action, cost, valid, d start columns, d
    feature columns) as columns, those with index ≤ `last`."""
    index = np.frombuffer(block.index, INDEX)
    kept = slice(None) if last is None else index <= last
    vectors = [np.frombuffer(column, FLOAT) for column in block[6:]]
    return {
        "start": np.column_stack(vectors[:d])[kept],
        "action": np.frombuffer(block.action, ACTION).astype(int)[kept],
        "features": np.column_stack(vectors[d:])[kept],
        "cost": np.frombuffer(block.cost, FLOAT)[kept],
        "run": np.full(block.count, run_id, dtype=int)[kept],
        "index": index.astype(int)[kept],
        "valid": np.frombuffer(block.valid, VALID)[kept],
    }


def _rows(
    session: Session, run_id: int, positions: list[int], last: int | None, covered: list[int]
) -> Columns:
    """The run's rows with index ≤ `last` outside the blocks that start at `covered`, the
    database picking the columns out of each stored vector (JSON_EXTRACT, ->>)."""
    d = len(positions)
    statement = select(
        TransitionRow.index,
        TransitionRow.action,
        TransitionRow.cost,
        TransitionRow.valid,
        *(TransitionRow.start_features[i].as_float() for i in positions),
        *(TransitionRow.features[i].as_float() for i in positions),
    ).where(TransitionRow.run_id == run_id)
    if last is not None:
        statement = statement.where(TransitionRow.index <= last)
    if covered:
        statement = statement.where(or_(*_outside(TransitionRow.index, covered)))
    return _columns(run_id, session.execute(statement.order_by(TransitionRow.index)).all(), d)


def no_transitions(d: int) -> Columns:
    """The columns of no transitions with d features."""
    return _columns(0, [], d)


def _columns(run_id: int, rows: Sequence[Row], d: int) -> Columns:
    """Columns from rows of (index, action, cost, valid, start…, features…) of one run."""
    vectors = np.array([row[4:] for row in rows], dtype=float).reshape(-1, 2 * d)
    return {
        "start": vectors[:, :d],
        "action": np.array([ACTION_NAMES.index(row[1]) for row in rows], dtype=int),
        "features": vectors[:, d:],
        "cost": np.array([row[2] for row in rows], dtype=float),
        "run": np.full(len(rows), run_id, dtype=int),
        "index": np.array([row[0] for row in rows], dtype=int),
        "valid": np.array([row[3] for row in rows], dtype=bool),
    }


def _outside(index: Any, covered: list[int]) -> list[Any]:
    """Conditions on a row's index, one of which holds exactly where no block of `covered`
    (their first indices, sorted) is: before, between and after them."""
    conditions = [index >= covered[-1] + BLOCK_TRANSITIONS]
    expected = 0
    for first in covered:
        if first > expected:
            conditions.append(index.between(expected, first - 1))
        expected = first + BLOCK_TRANSITIONS
    return conditions
