"""Imported datasets: which datasets this database has loaded, so a second import is refused.

Revision ID: 0007
Revises: 0006
Create Date: 2026-12-16 15:45:00.000000
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0007"
down_revision: str | None = "0006"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "imported_datasets",
        sa.Column("id", sa.String(64), primary_key=True),
        sa.Column("imported_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("run_ids", sa.JSON(), nullable=False),
    )


def downgrade() -> None:
    op.drop_table("imported_datasets")
