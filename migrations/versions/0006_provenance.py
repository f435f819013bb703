"""Provenance: what produced each run (rig file, thresholds, loop, actions, simulator, code) and
each model (code, exact inputs). Rows from before have none.

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-16 15:30:00.000000
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0006"
down_revision: str | None = "0005"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    for table in ("runs", "models"):
        with op.batch_alter_table(table) as batch:
            batch.add_column(sa.Column("provenance", sa.JSON(), nullable=True))


def downgrade() -> None:
    for table in ("runs", "models"):
        with op.batch_alter_table(table) as batch:
            batch.drop_column("provenance")
