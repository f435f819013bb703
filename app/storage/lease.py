"""A rig's lease: one server drives a rig at a time, and proves it is alive by a heartbeat.

A second server for the same rig refuses to start while the lease is live, naming its holder; a
lease whose holder stopped renewing expires, and the next server takes it over (at once when the
holder ran on the same host and its process is gone). Only the lease
holder may close its rig's runs left "running", so a second server never ends a live run.

Every lease time is the database's clock, never a server's own: two lab PCs whose clocks differ
by more than the lease's time still agree on whether it is live.
"""

from __future__ import annotations

import logging
import os
import secrets
import socket
import threading
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

from sqlalchemy import delete, insert, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, sessionmaker

from app.storage.db import database_now
from app.storage.models import RigLease

log = logging.getLogger(__name__)

LEASE_TTL_S = 15.0
HEARTBEAT_S = 5.0


class RigLeaseHeld(RuntimeError):
    """Another live server drives this rig; the message names it (host, pid, since)."""


@dataclass(frozen=True)
class Holder:
    """Who holds a lease: a random id for this process, and where it runs."""

    id: str
    host: str
    pid: int

    @classmethod
    def this_process(cls) -> Holder:
        return cls(secrets.token_hex(8), socket.gethostname(), os.getpid())


def acquire(
    session_factory: sessionmaker, rig: str, holder: Holder, ttl_s: float = LEASE_TTL_S
) -> None:
    """Take the rig's lease, or raise RigLeaseHeld if another holder's lease is still live.

    An expired lease is replaced only where it is still the one read (its holder unchanged), and
    a first lease is an insert on the rig's key: of two servers starting together, one wins.
    """
    try:
        with session_factory.begin() as session:
            current = session.scalars(
                select(RigLease).where(RigLease.rig == rig).with_for_update()
            ).first()
            now = database_now(session)
            values = {
                "holder": holder.id,
                "host": holder.host,
                "pid": holder.pid,
                "since": now,
                "renewed_at": now,
                "expires_at": now + timedelta(seconds=ttl_s),
            }
            if current is None:
                session.execute(insert(RigLease).values(rig=rig, **values))
                return
            if is_live(current, now) and not _died_here(current, holder):
                raise RigLeaseHeld(_held_message(rig, current))
            taken = session.execute(
                update(RigLease)
                .where(RigLease.rig == rig, RigLease.holder == current.holder)
                .values(**values)
            )
            if taken.rowcount == 1:
                return
    except IntegrityError:
        pass  # another server inserted the first lease meanwhile
    with session_factory() as session:
        winner = session.scalars(select(RigLease).where(RigLease.rig == rig)).one()
        raise RigLeaseHeld(_held_message(rig, winner))


def renew(session: Session, rig: str, holder: Holder, ttl_s: float = LEASE_TTL_S) -> bool:
    """Extend the lease if this holder still has it; False if it was lost (taken over)."""
    now = database_now(session)
    result = session.execute(
        update(RigLease)
        .where(RigLease.rig == rig, RigLease.holder == holder.id)
        .values(renewed_at=now, expires_at=now + timedelta(seconds=ttl_s))
    )
    return result.rowcount == 1


def release(session: Session, rig: str, holder: Holder) -> None:
    session.execute(delete(RigLease).where(RigLease.rig == rig, RigLease.holder == holder.id))


class Heartbeat:
    """Renews a held lease on its own thread until stopped; calls `on_lost` if it was taken
    over (a server whose database stalled past the lease's time), which must stop the rig."""

    def __init__(
        self,
        session_factory: sessionmaker,
        rig: str,
        holder: Holder,
        interval_s: float = HEARTBEAT_S,
        ttl_s: float = LEASE_TTL_S,
    ) -> None:
        self._session_factory = session_factory
        self.rig, self.holder = rig, holder
        self._interval_s, self._ttl_s = interval_s, ttl_s
        self._stop = threading.Event()
        self.on_lost: Callable[[], None] = lambda: None
        self._thread = threading.Thread(target=self._run, name="rig-lease", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        """Stop renewing and give the lease back, so the next server need not wait."""
        self._stop.set()
        self._thread.join(timeout=self._interval_s + 5.0)
        with self._session_factory.begin() as session:
            release(session, self.rig, self.holder)

    def _run(self) -> None:
        while not self._stop.wait(self._interval_s):
            try:
                with self._session_factory.begin() as session:
                    held = renew(session, self.rig, self.holder, self._ttl_s)
            except Exception:  # a database hiccup: try again at the next beat
                log.exception("could not renew the lease of rig %r", self.rig)
                continue
            if not held:
                log.error("the lease of rig %r was taken over by another server", self.rig)
                self.on_lost()
                return


def is_live(lease: RigLease, now: datetime) -> bool:
    """Not expired at `now` (the database's clock): its server renewed it within its time."""
    return _aware(lease.expires_at) > now


def _died_here(lease: RigLease, holder: Holder) -> bool:
    """The lease's server ran on this host and its process is gone (killed, crashed): the lease
    is stale at once, as a pid file would be, with no need to wait for it to expire."""
    if lease.host != holder.host:
        return False
    if lease.pid == holder.pid:  # this very process id: an earlier life (a restarted container)
        return True
    try:
        os.kill(lease.pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:  # alive, another user's
        return False
    return False


def _held_message(rig: str, lease: RigLease) -> str:
    return (
        f"rig {rig!r} is driven by another server: {lease.host} pid {lease.pid}, since "
        f"{_aware(lease.since).isoformat(timespec='seconds')} (lease renewed "
        f"{_aware(lease.renewed_at).isoformat(timespec='seconds')}); stop it, or give this "
        "server another rig (--rig-name)"
    )


def _aware(value: datetime) -> datetime:
    """SQLite hands back naive datetimes; everything stored is UTC."""
    return value if value.tzinfo is not None else value.replace(tzinfo=UTC)
