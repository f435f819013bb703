"""Runs record the H̄ of the revolutions held before their first transition (the settle phase).

Revision ID: 0008
Revises: 0007
Create Date: 2026-12-16 15:50:00.000000
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0008"
down_revision: str | None = "0007"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("runs") as batch:
        batch.add_column(sa.Column("settle_h_bars", sa.JSON(), nullable=True))
    runs = sa.table("runs", sa.column("settle_h_bars", sa.JSON()))
    op.execute(runs.update().values(settle_h_bars=[]))
    with op.batch_alter_table("runs") as batch:
        batch.alter_column("settle_h_bars", existing_type=sa.JSON(), nullable=False)


def downgrade() -> None:
    with op.batch_alter_table("runs") as batch:
        batch.drop_column("settle_h_bars")
