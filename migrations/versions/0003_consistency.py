"""ids never reused: AUTOINCREMENT on SQLite

Without AUTOINCREMENT, SQLite gives a new row the largest id + 1, so deleting the newest
machine and creating another reused its id, and a stale ETag ``"3.1"`` of the deleted
machine matched the new machine 3. The tables are recreated (batch mode) with
``sqlite_autoincrement``; the copied rows set ``sqlite_sequence`` to the largest id kept.
On PostgreSQL this is a no-op: a SERIAL id comes from a sequence, which never goes back.

Revision ID: 0003_consistency
Revises: 0002
Create Date: 2026-12-14 01:50:00
"""

from collections.abc import Sequence

from alembic import op

revision: str = "0003_consistency"
down_revision: str | None = "0002"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

#: parents first; every table whose integer id is in an API path or an ETag
TABLES = ("machines", "machine_revisions", "snapshots")


def _recreate(autoincrement: bool) -> None:
    if op.get_bind().dialect.name != "sqlite":
        return
    for table in TABLES:
        with op.batch_alter_table(
            table, recreate="always", table_kwargs={"sqlite_autoincrement": autoincrement}
        ):
            pass


def upgrade() -> None:
    _recreate(autoincrement=True)


def downgrade() -> None:
    _recreate(autoincrement=False)
