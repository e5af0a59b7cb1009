"""at most one local key: a unique partial index on api_keys(local) WHERE local

Two processes starting together could both create the first-start local user (a check
then an insert). The index makes a second one impossible on SQLite and PostgreSQL alike.
A database that already has several local keys keeps one: the oldest active one, else
the oldest (so a revoked local user stays revoked). The others, whose secrets were never
shown to anyone, are merged into it: their browser sessions and sign-in tokens move to
the kept key, and their rows are deleted.

Revision ID: 0010_one_local_key
Revises: 0009_alarms
Create Date: 2026-12-18 19:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0010_one_local_key"
down_revision: str | None = "0009_alarms"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    db = op.get_bind()
    rows = db.execute(sa.text("SELECT id, revoked_at FROM api_keys WHERE local ORDER BY id")).all()
    if len(rows) > 1:
        active = [row for row in rows if row.revoked_at is None]
        keep = (active or rows)[0].id
        duplicates = [row.id for row in rows if row.id != keep]
        for table in ("browser_sessions", "signin_tokens"):
            db.execute(
                sa.text(f"UPDATE {table} SET key_id = :keep WHERE key_id IN :ids").bindparams(
                    sa.bindparam("ids", expanding=True)
                ),
                {"keep": keep, "ids": duplicates},
            )
        db.execute(
            sa.text("DELETE FROM api_keys WHERE id IN :ids").bindparams(
                sa.bindparam("ids", expanding=True)
            ),
            {"ids": duplicates},
        )
    op.create_index(
        "uq_api_keys_local",
        "api_keys",
        ["local"],
        unique=True,
        sqlite_where=sa.text("local"),
        postgresql_where=sa.text("local"),
    )


def downgrade() -> None:
    op.drop_index("uq_api_keys_local", table_name="api_keys")
