"""Rigs: every rig with data in this database, who drives each now, and which is this server's."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.deps import RigDep, SessionDep
from app.api.schemas import RigListingOut
from app.service import catalog

router = APIRouter(prefix="/rigs", tags=["rigs"])


@router.get("")
def list_rigs(session: SessionDep, rig: RigDep) -> list[RigListingOut]:
    """By name: rigs that recorded runs, own policies or settings, or hold a lease (a server
    running now), with the lease's holder and last heartbeat; `live` once it has not expired."""
    return [
        RigListingOut.model_validate(listing, from_attributes=True)
        for listing in catalog.rigs(session, rig.rig_name)
    ]
