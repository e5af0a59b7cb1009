"""Measurements of a snapshot: running records (their analysed results)."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import or_, select
from sqlalchemy.orm import Session

from app.db.models import RunningRow, SnapshotRow


def running_history(session: Session, machine_id: int) -> list[tuple[RunningRow, SnapshotRow]]:
    """Every running measurement of a machine with its snapshot, oldest snapshot first."""
    rows = session.execute(
        select(RunningRow, SnapshotRow)
        .join(SnapshotRow, SnapshotRow.id == RunningRow.snapshot_id)
        .where(RunningRow.machine_id == machine_id)
        .order_by(SnapshotRow.taken_at, RunningRow.id)
    ).all()
    return [(r, t) for r, t in rows]


def latest_running(session: Session, machine_id: int) -> tuple[RunningRow, SnapshotRow] | None:
    """The running measurement of the machine's most recent snapshot that has one."""
    rows = running_history(session, machine_id)
    return rows[-1] if rows else None


def last_measurement(session: Session, machine_id: int) -> datetime | None:
    """When the machine's latest snapshot with measured data, an identification or running
    records was taken."""
    has_running = select(RunningRow.id).where(RunningRow.snapshot_id == SnapshotRow.id).exists()
    return session.scalars(
        select(SnapshotRow.taken_at)
        .where(SnapshotRow.machine_id == machine_id)
        .where(
            or_(
                SnapshotRow.measured.is_not(None),
                SnapshotRow.identification.is_not(None),
                has_running,
            )
        )
        .order_by(SnapshotRow.taken_at.desc())
    ).first()
