"""Measurements of a snapshot: uploaded files (FRFs, time records) and running records
(their analysed results)."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import datetime
from typing import Any

from sqlalchemy import or_, select
from sqlalchemy.orm import Session

from app.db.models import MeasurementRow, RunningRow, SnapshotRow
from app.errors import NotFound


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


def add_running(session: Session, **fields: Any) -> RunningRow:
    """Store a running measurement (the caller's transaction); its id and created_at set."""
    row = RunningRow(**fields)
    session.add(row)
    session.flush()
    _ = row.created_at
    return row


def get_running(session: Session, running_id: int) -> tuple[RunningRow, datetime]:
    """A running measurement and its snapshot's taken_at; NotFound otherwise."""
    row = session.get(RunningRow, running_id)
    if row is None:
        raise NotFound(f"running measurement {running_id} not found", "id")
    snap = session.get(SnapshotRow, row.snapshot_id)
    assert snap is not None  # cascade: a running row never outlives its snapshot
    return row, snap.taken_at


def running_of_snapshot(session: Session, snapshot_id: int) -> list[RunningRow]:
    """A snapshot's running measurements, oldest first."""
    return list(
        session.scalars(
            select(RunningRow).where(RunningRow.snapshot_id == snapshot_id).order_by(RunningRow.id)
        )
    )


def add_measurements(session: Session, rows: Sequence[MeasurementRow]) -> list[MeasurementRow]:
    """Store uploaded files' rows (the caller's transaction); their ids set."""
    session.add_all(rows)
    session.flush()
    return list(rows)


def measurements_of(
    session: Session, snapshot_id: int, kind: str | None = None
) -> list[MeasurementRow]:
    """A snapshot's uploaded files in upload order, of one ``kind`` when given."""
    q = select(MeasurementRow).where(MeasurementRow.snapshot_id == snapshot_id)
    if kind is not None:
        q = q.where(MeasurementRow.kind == kind)
    return list(session.scalars(q.order_by(MeasurementRow.id)))


def measurement_of(session: Session, snapshot_id: int, measurement_id: int) -> MeasurementRow:
    """One uploaded file of a snapshot; NotFound when the snapshot has no such file."""
    row = session.get(MeasurementRow, measurement_id)
    if row is None or row.snapshot_id != snapshot_id:
        raise NotFound(f"measurement {measurement_id} of snapshot {snapshot_id} not found", "id")
    return row
