"""A video's size in bytes is 64-bit: PostgreSQL's integer stops at 2 GiB, which a run's video
passes in about ten hours. (Downgrading fails on PostgreSQL while a video is larger.)

Revision ID: 0013
Revises: 0012
Create Date: 2026-12-24 14:00:00.000000
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0013"
down_revision: str | None = "0012"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("videos") as batch:
        batch.alter_column("bytes", existing_type=sa.Integer(), type_=sa.BigInteger())


def downgrade() -> None:
    with op.batch_alter_table("videos") as batch:
        batch.alter_column("bytes", existing_type=sa.BigInteger(), type_=sa.Integer())
