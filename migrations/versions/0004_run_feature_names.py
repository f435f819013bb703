"""Runs name the feature columns of their transitions' vectors; older runs recorded H̄ and std H.

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-16 14:30:00.000000
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0004"
down_revision: str | None = "0003"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

# What every run recorded before this revision (app.vision.features.LEGACY_FEATURE_NAMES).
LEGACY_FEATURE_NAMES = ["h_bar", "h_std"]


def upgrade() -> None:
    with op.batch_alter_table("runs") as batch:
        batch.add_column(sa.Column("feature_names", sa.JSON(), nullable=True))
    runs = sa.table("runs", sa.column("feature_names", sa.JSON()))
    op.execute(runs.update().values(feature_names=LEGACY_FEATURE_NAMES))
    with op.batch_alter_table("runs") as batch:
        batch.alter_column("feature_names", existing_type=sa.JSON(), nullable=False)


def downgrade() -> None:
    with op.batch_alter_table("runs") as batch:
        batch.drop_column("feature_names")
