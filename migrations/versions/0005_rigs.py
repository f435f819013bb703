"""Rigs: runs, policies and settings belong to a rig; models record their runs' rigs; leases.

Existing rows move to the rig named by the migrating server (`rig_name` in the Alembic config's
attributes, default "sim"): a database that had one rig had the one that server drives.

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-16 14:30:00.000000
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import context, op

revision: str = "0005"
down_revision: str | None = "0004"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

RIG_NAME_LENGTH = 64


def upgrade() -> None:
    rig = context.config.attributes.get("rig_name", "sim")
    for table in ("runs", "policies"):
        with op.batch_alter_table(table) as batch:
            batch.add_column(
                sa.Column("rig", sa.String(RIG_NAME_LENGTH), nullable=False, server_default=rig)
            )
            batch.create_index(f"ix_{table}_rig", ["rig"])
        with op.batch_alter_table(table) as batch:
            batch.alter_column("rig", server_default=None)
    with op.batch_alter_table("models") as batch:
        batch.add_column(sa.Column("rigs", sa.JSON(), nullable=True))
    op.execute(sa.text("UPDATE models SET rigs = :rigs").bindparams(rigs=f'["{rig}"]'))
    with op.batch_alter_table("models") as batch:
        batch.alter_column("rigs", nullable=False)
    _rebuild_rig_settings(["rig", "key"], sa.literal(rig).label("rig"))
    op.create_table(
        "rig_leases",
        sa.Column("rig", sa.String(RIG_NAME_LENGTH), primary_key=True),
        sa.Column("holder", sa.String(64), nullable=False),
        sa.Column("host", sa.String(255), nullable=False),
        sa.Column("pid", sa.Integer(), nullable=False),
        sa.Column("since", sa.DateTime(timezone=True), nullable=False),
        sa.Column("renewed_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("expires_at", sa.DateTime(timezone=True), nullable=False),
    )


def downgrade() -> None:
    op.drop_table("rig_leases")
    _rebuild_rig_settings(["key"])
    with op.batch_alter_table("models") as batch:
        batch.drop_column("rigs")
    for table in ("runs", "policies"):
        with op.batch_alter_table(table) as batch:
            batch.drop_index(f"ix_{table}_rig")
            batch.drop_column("rig")


def _rebuild_rig_settings(primary_key: list[str], *extra: sa.ColumnElement) -> None:
    """A new rig_settings keyed by `primary_key`, its rows copied (with `extra` columns)."""
    old = sa.table("rig_settings", sa.column("key"), sa.column("value"))
    columns = [
        sa.Column("key", sa.String(64), nullable=False),
        sa.Column("value", sa.JSON(), nullable=False),
    ]
    if "rig" in primary_key:
        columns.insert(0, sa.Column("rig", sa.String(RIG_NAME_LENGTH), nullable=False))
    op.create_table(
        "rig_settings_new",
        *columns,
        sa.PrimaryKeyConstraint(*primary_key, name=f"pk_rig_settings_{'_'.join(primary_key)}"),
    )
    names = ["key", "value", *(column.name for column in extra)]
    new = sa.table("rig_settings_new", *map(sa.column, names))
    op.execute(new.insert().from_select(names, sa.select(old.c.key, old.c.value, *extra)))
    op.drop_table("rig_settings")
    op.rename_table("rig_settings_new", "rig_settings")
