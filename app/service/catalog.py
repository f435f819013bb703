"""The read side: pages of the stored runs (with their videos), transitions, frames, models and
policies, and the rigs with data, as plain objects (app.service.stored, app.service.run_state);
a missing id is NotFound."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterator
from datetime import datetime

from sqlalchemy import func, select
from sqlalchemy.orm import Session, sessionmaker

from app.service.errors import NotFound
from app.service.run_state import RunState
from app.service.stored import (
    Lease,
    RigListing,
    StoredFrame,
    StoredModel,
    StoredPolicy,
    StoredTransition,
)
from app.storage import queries
from app.storage.db import database_now
from app.storage.lease import is_live
from app.storage.models import ModelRow, PolicyRow, RigLease, RigSetting, Run

CSV_COLUMNS = ("index", "start_h_bar", "action", "h_bar", "cost", "valid")


def _scored(session: Session, rows: list[Run]) -> list[RunState]:
    """The runs, each evaluation with H̄, C̄ and R̄ over its valid revolutions."""
    summaries = queries.mean_h_bar_and_cost(
        session, [row.id for row in rows if row.kind == "evaluation"]
    )
    states = [RunState.stored(row) for row in rows]
    return [
        state.scored(*summaries[state.id]) if state.id in summaries else state for state in states
    ]


def runs(session: Session, rig: str | None, offset: int, limit: int) -> tuple[int, list[RunState]]:
    """Every rig's runs (`rig`: one rig's), newest first: the total and one page."""
    statement = select(Run).order_by(Run.id.desc())
    if rig is not None:
        statement = statement.where(Run.rig == rig)
    total, rows = queries.page(session, statement, offset, limit)
    return total, _scored(session, rows)


def run(session: Session, run_id: int) -> RunState:
    row = _stored_run(session, run_id)
    return _scored(session, [row])[0]


def _stored_run(session: Session, run_id: int) -> Run:
    row = session.get(Run, run_id)
    if row is None:
        raise NotFound(f"run {run_id} not found")
    return row


def transitions(
    session: Session, run_id: int, offset: int, limit: int
) -> tuple[int, list[StoredTransition]]:
    """The run's transitions in order: the total and one page."""
    _stored_run(session, run_id)
    total, rows = queries.page(session, queries.transitions_in_order(run_id), offset, limit)
    return total, [StoredTransition.of(row) for row in rows]


def transitions_csv(session: Session, session_factory: sessionmaker, run_id: int) -> Iterator[str]:
    """All of the run's transitions as CSV text (NotFound at once, before the first chunk), one
    chunk per batch read, in a session of its own: `session` is closed before the text is sent."""
    _stored_run(session, run_id)
    return _csv_chunks(session_factory, run_id)


def _csv_chunks(session_factory: sessionmaker, run_id: int) -> Iterator[str]:
    text = io.StringIO()
    writer = csv.writer(text)
    writer.writerow(CSV_COLUMNS)
    with session_factory() as session:
        for rows in queries.stream_transition_columns(session, run_id, CSV_COLUMNS):
            writer.writerows(rows)
            yield text.getvalue()
            text.seek(0)
            text.truncate()
    yield text.getvalue()


def frames(session: Session, run_id: int, offset: int, limit: int) -> tuple[int, list[StoredFrame]]:
    """The run's frames in order: the total and one page."""
    _stored_run(session, run_id)
    total, rows = queries.page(session, queries.frames_in_order(run_id), offset, limit)
    return total, [StoredFrame.of(row) for row in rows]


def models(
    session: Session, rig: str | None, offset: int, limit: int
) -> tuple[int, list[StoredModel]]:
    """The models, newest first (`rig`: those fitted on runs of that rig, among others)."""
    statement = select(ModelRow).order_by(ModelRow.id.desc())
    if rig is not None:  # a JSON list: read the short column, not the fits, and pick here
        rigs_of = session.execute(select(ModelRow.id, ModelRow.rigs)).all()
        statement = statement.where(
            ModelRow.id.in_([id_ for id_, names in rigs_of if rig in names])
        )
    total, rows = queries.page(session, statement, offset, limit)
    return total, [StoredModel.of(row) for row in rows]


def model(session: Session, model_id: int) -> StoredModel:
    row = session.get(ModelRow, model_id)
    if row is None:
        raise NotFound(f"model {model_id} not found")
    return StoredModel.of(row)


def policies(session: Session, offset: int, limit: int) -> tuple[int, list[StoredPolicy]]:
    """Every rig's policies, newest first."""
    statement = select(PolicyRow).order_by(PolicyRow.id.desc())
    total, rows = queries.page(session, statement, offset, limit)
    return total, [StoredPolicy.of(row) for row in rows]


def rigs(session: Session, this_rig: str) -> list[RigListing]:
    """By name: rigs that recorded runs, own policies or settings, or hold a lease (a server
    running now), with the lease's holder and last heartbeat; live until it expires by the
    database's clock, the one every server's leases are kept by."""
    counts = dict(session.execute(select(Run.rig, func.count()).group_by(Run.rig)).all())
    leases = {lease.rig: lease for lease in session.scalars(select(RigLease))}
    now = database_now(session)
    names = {this_rig, *counts, *leases}
    names |= set(session.scalars(select(PolicyRow.rig).distinct()))
    names |= set(session.scalars(select(RigSetting.rig).distinct()))
    return [
        RigListing(
            name=name,
            this_server=name == this_rig,
            runs=counts.get(name, 0),
            lease=_lease(leases[name], now) if name in leases else None,
        )
        for name in sorted(names)
    ]


def _lease(lease: RigLease, now: datetime) -> Lease:
    return Lease(
        host=lease.host,
        pid=lease.pid,
        since=lease.since,
        renewed_at=lease.renewed_at,
        expires_at=lease.expires_at,
        live=is_live(lease, now),
    )
