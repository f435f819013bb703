"""Rigs: every rig with data in this database, who drives each now, and which is this server's."""

from __future__ import annotations

from datetime import datetime

from fastapi import APIRouter
from sqlalchemy import func, select

from app.api.deps import RigDep, SessionDep
from app.api.schemas import LeaseOut, RigListingOut
from app.storage.db import database_now
from app.storage.lease import is_live
from app.storage.models import PolicyRow, RigLease, RigSetting, Run

router = APIRouter(prefix="/rigs", tags=["rigs"])


@router.get("")
def list_rigs(session: SessionDep, rig: RigDep) -> list[RigListingOut]:
    """By name: rigs that recorded runs, own policies or settings, or hold a lease (a server
    running now), with the lease's holder and last heartbeat; `live` once it has not expired."""
    runs = dict(session.execute(select(Run.rig, func.count()).group_by(Run.rig)).all())
    leases = {lease.rig: lease for lease in session.scalars(select(RigLease))}
    now = database_now(session)  # the clock the leases are kept by
    names = {rig.rig_name, *runs, *leases}
    names |= set(session.scalars(select(PolicyRow.rig).distinct()))
    names |= set(session.scalars(select(RigSetting.rig).distinct()))
    return [
        RigListingOut(
            name=name,
            this_server=name == rig.rig_name,
            runs=runs.get(name, 0),
            lease=lease_out(leases[name], now) if name in leases else None,
        )
        for name in sorted(names)
    ]


def lease_out(lease: RigLease, now: datetime) -> LeaseOut:
    return LeaseOut(
        host=lease.host,
        pid=lease.pid,
        since=lease.since,
        renewed_at=lease.renewed_at,
        expires_at=lease.expires_at,
        live=is_live(lease, now),
    )
