"""one store for running records: running_measurements moves into measurements

Each running_measurements row (one upload to …/running: its files as received, the points
used and the analysis result) becomes a measurements row of kind ``running`` holding the
same files, points, result, snapshot, created_at and created_by; its machine is its
snapshot's (as it always was). The row keeps answering its old id: ``legacy_id`` stores
it, and the measurements id counter is first moved past every old running id, so the ids
of later running uploads (their measurement ids) never equal a legacy one. No other table
names a running measurement (statuses, limits, cache and jobs hold none of their ids).

A moved row's ``summary`` lists no decoded records (the old table kept the files only, a
binary universal file without its bytes), and its ``data`` is an empty .npz archive.

The downgrade moves every analysed running row back (id: its legacy id, else its
measurement id) and drops the new columns.

Revision ID: 0011_one_running_store
Revises: 0010_one_local_key
Create Date: 2026-12-21 21:40:00
"""

import io
from collections.abc import Sequence
from typing import Any

import numpy as np
import sqlalchemy as sa
from alembic import op

revision: str = "0011_one_running_store"
down_revision: str | None = "0010_one_local_key"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

JSON = sa.JSON(none_as_null=True)
WHEN = sa.DateTime(timezone=True)

running = sa.table(
    "running_measurements",
    sa.column("id", sa.Integer()),
    sa.column("snapshot_id", sa.Integer()),
    sa.column("machine_id", sa.Integer()),
    sa.column("files", JSON),
    sa.column("points", JSON),
    sa.column("result", JSON),
    sa.column("created_at", WHEN),
    sa.column("created_by", sa.String()),
)
measurements = sa.table(
    "measurements",
    sa.column("id", sa.Integer()),
    sa.column("snapshot_id", sa.Integer()),
    sa.column("kind", sa.String()),
    sa.column("filename", sa.String()),
    sa.column("file_format", sa.String()),
    sa.column("summary", JSON),
    sa.column("data", sa.LargeBinary()),
    sa.column("created_at", WHEN),
    sa.column("created_by", sa.String()),
    sa.column("result", JSON),
    sa.column("files", JSON),
    sa.column("points", JSON),
    sa.column("legacy_id", sa.Integer()),
)
snapshots = sa.table("snapshots", sa.column("id", sa.Integer()), sa.column("machine_id"))


def _file_format(file: dict[str, Any]) -> str:
    """uff or csv, as the reader tells them: a universal file's first non-blank line is
    -1; a binary universal file was stored without its text."""
    text = file.get("text")
    return "uff" if text is None or text.lstrip().startswith("-1") else "csv"


def _empty_npz() -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf)
    return buf.getvalue()


def _move_counter_past(db: sa.Connection, table: str, top: int) -> None:
    """Make the next id of ``table`` greater than ``top`` (never lower it)."""
    if db.dialect.name == "sqlite":  # AUTOINCREMENT: max(seq, max(rowid)) + 1
        db.execute(
            sa.text("UPDATE sqlite_sequence SET seq = :top WHERE name = :t AND seq < :top"),
            {"t": table, "top": top},
        )
        db.execute(
            sa.text(
                "INSERT INTO sqlite_sequence (name, seq) SELECT :t, :top WHERE NOT EXISTS "
                "(SELECT 1 FROM sqlite_sequence WHERE name = :t)"
            ),
            {"t": table, "top": top},
        )
    else:  # PostgreSQL: the serial's sequence; nextval reads (and skips) its next value
        db.execute(
            sa.text(
                "SELECT setval(pg_get_serial_sequence(:t, 'id'), "
                "GREATEST(:top, nextval(pg_get_serial_sequence(:t, 'id'))))"
            ),
            {"t": table, "top": top},
        )


def upgrade() -> None:
    with op.batch_alter_table("measurements", schema=None) as batch_op:
        batch_op.add_column(sa.Column("result", sa.JSON(), nullable=True))
        batch_op.add_column(sa.Column("files", sa.JSON(), nullable=True))
        batch_op.add_column(sa.Column("points", sa.JSON(), nullable=True))
        batch_op.add_column(sa.Column("legacy_id", sa.Integer(), nullable=True))
    op.create_index("ix_measurements_legacy_id", "measurements", ["legacy_id"], unique=True)
    db = op.get_bind()
    top = db.execute(
        sa.select(
            sa.func.max(running.c.id),
            sa.select(sa.func.max(measurements.c.id)).scalar_subquery(),
        )
    ).one()
    if top[0] is not None:
        _move_counter_past(db, "measurements", max(top[0], top[1] or 0))
    empty = _empty_npz()
    for row in db.execute(sa.select(running).order_by(running.c.id)).all():
        result = row.result
        given = result.get("speed_rpm") if result.get("speed_source") == "given" else None
        db.execute(
            measurements.insert().values(
                snapshot_id=row.snapshot_id,
                kind="running",
                filename=", ".join(f["name"] for f in row.files)[:300],
                file_format=_file_format(row.files[0]) if row.files else "uff",
                summary={"records": [], "speed_rpm": given},
                data=empty,
                created_at=row.created_at,
                created_by=row.created_by,
                result=result,
                files=row.files,
                points=row.points,
                legacy_id=row.id,
            )
        )
    op.drop_table("running_measurements")


def downgrade() -> None:
    op.create_table(
        "running_measurements",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column(
            "snapshot_id",
            sa.Integer(),
            sa.ForeignKey("snapshots.id", ondelete="CASCADE"),
            nullable=False,
            index=True,
        ),
        sa.Column(
            "machine_id",
            sa.Integer(),
            sa.ForeignKey("machines.id", ondelete="CASCADE"),
            nullable=False,
            index=True,
        ),
        sa.Column("files", sa.JSON(), nullable=False),
        sa.Column("points", sa.JSON(), nullable=False),
        sa.Column("result", sa.JSON(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("created_by", sa.String(300), nullable=True),
        sqlite_autoincrement=True,
    )
    db = op.get_bind()
    analysed = measurements.c.result.is_not(None)
    public_id = sa.func.coalesce(measurements.c.legacy_id, measurements.c.id)
    columns = ["id", "snapshot_id", "machine_id", "files", "points", "result"]
    db.execute(
        running.insert().from_select(
            [*columns, "created_at", "created_by"],
            sa.select(
                public_id,
                measurements.c.snapshot_id,
                snapshots.c.machine_id,
                measurements.c.files,
                measurements.c.points,
                measurements.c.result,
                measurements.c.created_at,
                measurements.c.created_by,
            )
            .join(snapshots, snapshots.c.id == measurements.c.snapshot_id)
            .where(analysed)
            .order_by(public_id),
        )
    )
    top = db.execute(sa.select(sa.func.max(running.c.id))).scalar()
    if top is not None:
        _move_counter_past(db, "running_measurements", top)
    db.execute(measurements.delete().where(analysed))
    op.drop_index("ix_measurements_legacy_id", table_name="measurements")
    with op.batch_alter_table(
        "measurements", schema=None, table_kwargs={"sqlite_autoincrement": True}
    ) as batch_op:
        batch_op.drop_column("legacy_id")
        batch_op.drop_column("points")
        batch_op.drop_column("files")
        batch_op.drop_column("result")
