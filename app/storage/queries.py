"""Reads the service needs: a fit's transitions, evaluation summaries, pages of any list."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np
from sqlalchemy import Row, Select, func, select
from sqlalchemy.orm import Session

from app.learning.transitions import TransitionSet
from app.storage import transition_blocks
from app.storage.models import FrameRow, Run, TransitionRow
from app.vision.features import PAPER_FEATURES, feature_columns, require_features


def transition_set(
    session: Session,
    run_ids: Sequence[int],
    features: Sequence[str] = PAPER_FEATURES,
    up_to: Mapping[int, int] | None = None,
) -> TransitionSet:
    """The transitions of the runs with the named features' columns (H̄ first; see
    app.vision.features.feature_columns). MissingFeature if a run did not record one.
    up_to: per run id, the last revolution index to read (a run still recording goes on).

    Read as columns (app.storage.transition_blocks), run by run: no row object is built, and
    10⁶ transitions read in a fraction of a second (benchmarks/fit_scale.py)."""
    columns = feature_columns(features)
    recorded = session.execute(
        select(Run.id, Run.feature_names).where(Run.id.in_(run_ids)).order_by(Run.id)
    ).all()
    runs = []
    for run_id, names in recorded:
        require_features(features, names, f"run {run_id}")
        positions = [names.index(column) for column in columns]
        last = None if up_to is None else up_to[run_id]
        runs.append(transition_blocks.read_run(session, run_id, positions, last))
    if not runs:
        return TransitionSet(**transition_blocks.no_transitions(len(columns)))
    return TransitionSet(**{name: np.concatenate([run[name] for run in runs]) for name in runs[0]})


def count_transitions(session: Session, run_ids: Sequence[int]) -> int:
    return int(session.scalar(select(func.count()).where(TransitionRow.run_id.in_(run_ids))) or 0)


def check_features(session: Session, run_ids: Sequence[int], features: Sequence[str]) -> None:
    """MissingFeature if one of the runs did not record one of the features."""
    recorded = session.execute(select(Run.id, Run.feature_names).where(Run.id.in_(run_ids)))
    for run_id, names in recorded:
        require_features(features, names, f"run {run_id}")


def transition_extents(session: Session, run_ids: Sequence[int]) -> dict[int, tuple[int, int]]:
    """(transitions recorded, last revolution index, -1 for none) of each run of `run_ids` that
    exists. Transitions are only ever appended, so equal extents are equal transitions."""
    rows = session.execute(
        select(Run.id, func.count(TransitionRow.index), func.max(TransitionRow.index))
        .outerjoin(TransitionRow, TransitionRow.run_id == Run.id)
        .where(Run.id.in_(run_ids))
        .group_by(Run.id)
    ).all()
    return {run_id: (int(count), -1 if last is None else int(last)) for run_id, count, last in rows}


def mean_h_bar_and_cost(session: Session, run_ids: Sequence[int]) -> dict[int, tuple[float, float]]:
    """(H̄, C̄) over the valid revolutions of each run that has any."""
    rows = session.execute(
        select(TransitionRow.run_id, func.avg(TransitionRow.h_bar), func.avg(TransitionRow.cost))
        .where(TransitionRow.run_id.in_(run_ids), TransitionRow.valid)
        .group_by(TransitionRow.run_id)
    ).all()
    return {run_id: (float(h_bar), float(c_bar)) for run_id, h_bar, c_bar in rows}


def page(session: Session, statement: Select, offset: int, limit: int) -> tuple[int, list[Any]]:
    """The number of rows `statement` selects, and `limit` of them from position `offset`."""
    total = session.scalar(select(func.count()).select_from(statement.order_by(None).subquery()))
    rows = session.scalars(statement.offset(offset).limit(limit)).all()
    return int(total or 0), list(rows)


def transitions_in_order(run_id: int) -> Select:
    return select(TransitionRow).where(TransitionRow.run_id == run_id).order_by(TransitionRow.index)


def frames_in_order(run_id: int) -> Select:
    return select(FrameRow).where(FrameRow.run_id == run_id).order_by(FrameRow.index)


def stream_transition_columns(
    session: Session, run_id: int, columns: Sequence[str], batch: int = 1000
) -> Iterator[Sequence[Row]]:
    """The run's transitions in order as batches of `columns`, read through a server-side cursor."""
    statement = (
        select(*(getattr(TransitionRow, name) for name in columns))
        .where(TransitionRow.run_id == run_id)
        .order_by(TransitionRow.index)
        .execution_options(yield_per=batch)
    )
    yield from session.execute(statement).partitions()


def rigs_of(session: Session, run_ids: Sequence[int]) -> list[str]:
    """The names of the rigs that recorded the runs, sorted."""
    return sorted(session.scalars(select(Run.rig).where(Run.id.in_(run_ids)).distinct()))
