"""Runs recorded before secrets were redacted lose them: a camera URL's password in a run's
provenance (its rig file) or in the reason it ended (a camera fault) reads `***` from now on.

Revision ID: 0009
Revises: 0008
Create Date: 2026-12-21 18:20:00.000000
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

from hardware.secrets import redact, redact_json

revision: str = "0009"
down_revision: str | None = "0008"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    runs = sa.table(
        "runs",
        sa.column("id", sa.Integer()),
        sa.column("provenance", sa.JSON()),
        sa.column("reason", sa.String()),
    )
    connection = op.get_bind()
    stored = connection.execute(sa.select(runs.c.id, runs.c.provenance, runs.c.reason)).all()
    for run_id, provenance, reason in stored:
        redacted = {
            "provenance": None if provenance is None else redact_json(provenance),
            "reason": None if reason is None else redact(reason),
        }
        if redacted != {"provenance": provenance, "reason": reason}:
            connection.execute(runs.update().where(runs.c.id == run_id).values(**redacted))


def downgrade() -> None:
    """Nothing to undo: a redacted secret is not kept anywhere."""
