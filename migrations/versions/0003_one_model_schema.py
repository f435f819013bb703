"""One model schema: stored fits name a seed's transition matrix "P" and its rewards "R", as the
CLI's `gyre fit --json`, the API and reproduce's results.json do (they were "transition" and
"reward" in stored fits).

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-16 14:30:00.000000
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0003"
down_revision: str | None = "0002"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

models = sa.table("models", sa.column("id", sa.Integer), sa.column("fit", sa.JSON))


def _rename(renames: dict[str, str]) -> None:
    connection = op.get_bind()
    for row in connection.execute(sa.select(models.c.id, models.c.fit)).all():
        fit = dict(row.fit)
        fit["seed_models"] = [
            {renames.get(key, key): value for key, value in seed.items()}
            for seed in fit["seed_models"]
        ]
        connection.execute(models.update().where(models.c.id == row.id).values(fit=fit))


def upgrade() -> None:
    _rename({"transition": "P", "reward": "R"})


def downgrade() -> None:
    _rename({"P": "transition", "R": "reward"})
