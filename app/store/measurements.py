"""Measurements of a snapshot, every kind in one table: uploaded files (FRFs, time
records) and running measurements (running records uploaded for analysis, with their
result)."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import datetime
from typing import Any, TypeVar

from sqlalchemy import ColumnElement, Select, Text, and_, cast, func, or_, select
from sqlalchemy.orm import Session, defer

from app.db.models import MeasurementRow, SnapshotRow
from app.errors import NotFound

from .rows import added

#: a running measurement: running records stored with their analysis
_ANALYSED = and_(MeasurementRow.kind == "running", MeasurementRow.result.is_not(None))
#: the running reads need the result and the file names, not the stored arrays (MBs)
_NO_ARRAYS = defer(MeasurementRow.data, raiseload=True)
#: the status and the fleet need the result alone, not the files kept as received (MBs)
_NO_FILES = defer(MeasurementRow.files, raiseload=True)


def _running_id_is(running_id: int) -> ColumnElement[bool]:
    """The row the running endpoints name ``running_id``: its legacy id, or its id when it
    has none (see :attr:`MeasurementRow.running_id`)."""
    return or_(
        MeasurementRow.legacy_id == running_id,
        and_(MeasurementRow.legacy_id.is_(None), MeasurementRow.id == running_id),
    )


def running_history(session: Session, machine_id: int) -> list[tuple[MeasurementRow, SnapshotRow]]:
    """Every running measurement of a machine with its snapshot, oldest snapshot first."""
    rows = session.execute(
        _running_of_machine(machine_id).order_by(SnapshotRow.taken_at, MeasurementRow.id)
    ).all()
    return [(r, t) for r, t in rows]


_Stmt = TypeVar("_Stmt", bound=Select[*tuple[Any, ...]])


def _of_machine(stmt: _Stmt, machine_id: int) -> _Stmt:
    """``stmt`` over the machine's analysed running measurements joined to their snapshots."""
    return stmt.join(SnapshotRow, SnapshotRow.id == MeasurementRow.snapshot_id).where(
        SnapshotRow.machine_id == machine_id, _ANALYSED
    )


def _running_of_machine(machine_id: int) -> Select[MeasurementRow, SnapshotRow]:
    return _of_machine(select(MeasurementRow, SnapshotRow), machine_id).options(_NO_ARRAYS)


def latest_running(session: Session, machine_id: int) -> tuple[MeasurementRow, SnapshotRow] | None:
    """The running measurement of the machine's most recent snapshot that has one (the
    last of :func:`running_history`), without its files."""
    # the ids first, then the two rows: sorting the joined whole rows (the snapshot's
    # modal results, the result) took a tenth of a running upload's time
    found = session.execute(
        _of_machine(select(MeasurementRow.id, SnapshotRow.id), machine_id)
        .order_by(SnapshotRow.taken_at.desc(), MeasurementRow.id.desc())
        .limit(1)
    ).first()
    if found is None:
        return None
    row = session.get(MeasurementRow, found[0], options=[_NO_ARRAYS, _NO_FILES])
    snap = session.get(SnapshotRow, found[1])
    assert row is not None and snap is not None  # just read, in the same transaction
    return row, snap


def last_measurement(session: Session, machine_id: int) -> datetime | None:
    """When the machine's latest snapshot with measured data, an identification or running
    records was taken."""
    has_running = (
        select(MeasurementRow.id)
        .where(MeasurementRow.snapshot_id == SnapshotRow.id, _ANALYSED)
        .exists()
    )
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


def add_running(session: Session, row: MeasurementRow) -> MeasurementRow:
    """Store a running measurement (the caller's transaction); its id and created_at set."""
    return added(session, row)


def get_running(session: Session, running_id: int) -> tuple[MeasurementRow, SnapshotRow]:
    """The running measurement the running endpoints name ``running_id``, and its snapshot;
    NotFound otherwise."""
    found = session.execute(
        select(MeasurementRow, SnapshotRow)
        .join(SnapshotRow, SnapshotRow.id == MeasurementRow.snapshot_id)
        .where(_ANALYSED, _running_id_is(running_id))
        .options(_NO_ARRAYS)
    ).first()
    if found is None:
        raise NotFound(f"running measurement {running_id} not found", "id")
    return found[0], found[1]


def running_of_snapshot(session: Session, snapshot_id: int) -> list[MeasurementRow]:
    """A snapshot's running measurements, oldest first."""
    return list(
        session.scalars(
            select(MeasurementRow)
            .where(MeasurementRow.snapshot_id == snapshot_id, _ANALYSED)
            .order_by(MeasurementRow.id)
            .options(_NO_ARRAYS)
        )
    )


def add_measurements(session: Session, rows: Sequence[MeasurementRow]) -> list[MeasurementRow]:
    """Store uploaded files' rows (the caller's transaction); their ids set."""
    session.add_all(rows)
    session.flush()
    return list(rows)


def measurements_of(
    session: Session, snapshot_id: int, kind: str | None = None, *, arrays: bool = True
) -> list[MeasurementRow]:
    """A snapshot's uploaded files in upload order, of one ``kind`` when given; without
    ``arrays``, their summaries only (the arrays, the result and the files as received
    are not read: a running result alone is 1.3 MB of JSON in FD-3's demo history)."""
    q = select(MeasurementRow).where(MeasurementRow.snapshot_id == snapshot_id)
    if kind is not None:
        q = q.where(MeasurementRow.kind == kind)
    if not arrays:
        q = q.options(_NO_ARRAYS, _NO_FILES, defer(MeasurementRow.result, raiseload=True))
    return list(session.scalars(q.order_by(MeasurementRow.id)))


def measurement_of(session: Session, snapshot_id: int, measurement_id: int) -> MeasurementRow:
    """One uploaded file of a snapshot; NotFound when the snapshot has no such file."""
    row = session.get(MeasurementRow, measurement_id)
    if row is None or row.snapshot_id != snapshot_id:
        raise NotFound(f"measurement {measurement_id} of snapshot {snapshot_id} not found", "id")
    return row


def stored_bytes(session: Session, machine_id: int | None = None) -> int:
    """Bytes of measurements stored for a machine (None: every machine): each row's arrays
    and the JSON text of the files kept with it."""
    size = func.length(MeasurementRow.data) + func.coalesce(
        func.length(cast(MeasurementRow.files, Text)), 0
    )
    q = select(func.coalesce(func.sum(size), 0))
    if machine_id is not None:
        q = q.join(SnapshotRow, SnapshotRow.id == MeasurementRow.snapshot_id).where(
            SnapshotRow.machine_id == machine_id
        )
    return int(session.scalar(q) or 0)
