"""Transitions also as columns, in blocks per run, for fits to read (app.storage.transition_blocks):
the table, and the blocks of every transition stored before it (it reads each row once: about
20 CPU seconds per 10⁶ transitions). Downgrading drops the blocks; the rows stay the record.

Revision ID: 0011
Revises: 0010
Create Date: 2026-12-23 18:00:00.000000
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

from app.storage.transition_blocks import seal_runs

revision: str = "0011"
down_revision: str | None = "0010"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "transition_blocks",
        sa.Column("run_id", sa.Integer(), sa.ForeignKey("runs.id"), primary_key=True),
        sa.Column("first_index", sa.Integer(), primary_key=True),
        sa.Column("count", sa.Integer(), nullable=False),
        sa.Column("n_features", sa.Integer(), nullable=False),
        *(
            sa.Column(name, sa.LargeBinary(), nullable=False)
            for name in ("index", "action", "cost", "valid", "start_features", "features")
        ),
    )
    connection = op.get_bind()
    runs = sa.table("runs", sa.column("id", sa.Integer()))
    seal_runs(connection, connection.scalars(sa.select(runs.c.id).order_by(runs.c.id)).all())


def downgrade() -> None:
    op.drop_table("transition_blocks")
