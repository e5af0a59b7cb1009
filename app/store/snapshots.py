"""Condition snapshots: a machine's revision with element factors, its modal results, its
measured data and identification report."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, load_only, selectinload

from app.db.models import SnapshotRow, utcnow
from app.errors import NotFound
from app.schemas import SnapshotCreate

from .machines import get_machine, revision_exists
from .rows import get_or_404


def insert_snapshot(
    session: Session,
    machine_id: int,
    revision_id: int,
    req: SnapshotCreate,
    condition: dict[str, Any],
    measured: dict[str, Any] | None,
    results: dict[str, Any],
    created_by: str,
) -> SnapshotRow:
    """Add a snapshot row in the caller's transaction, made by ``created_by`` (the audit
    label; it also signs the measured data given with it); NotFound when the machine or
    its revision was deleted since it was read (a delete racing the creation)."""
    get_machine(session, machine_id)
    if not revision_exists(session, revision_id):
        raise NotFound(f"machine {machine_id} not found", "id")
    taken_at = utc(req.taken_at or utcnow())
    row = SnapshotRow(
        machine_id=machine_id,
        revision_id=revision_id,
        label=req.label,
        taken_at=taken_at,
        condition=condition,
        notes=req.notes,
        measured=measured,
        results=results,
        created_by=created_by,
        measured_by=created_by if measured is not None else None,
        measured_at=utc(req.measured_at or taken_at) if measured is not None else None,
    )
    session.add(row)
    try:
        session.flush()
    except IntegrityError:  # the machine went between the check and the insert
        raise NotFound(f"machine {machine_id} not found", "id") from None
    _ = row.revision.number  # loaded for the answer
    return row


def utc(t: datetime) -> datetime:
    """A naive time read as UTC."""
    return t.replace(tzinfo=UTC) if t.tzinfo is None else t


#: The columns of a snapshot's summary (the list): none of its JSON documents.
_SUMMARY = (
    SnapshotRow.machine_id,
    SnapshotRow.revision_id,
    SnapshotRow.label,
    SnapshotRow.taken_at,
    SnapshotRow.notes,
    SnapshotRow.created_at,
    SnapshotRow.created_by,
)


def list_snapshots(session: Session, machine_id: int, summary: bool = False) -> list[SnapshotRow]:
    """A machine's snapshots by taken_at, their revisions loaded (NotFound: no machine);
    with ``summary`` only the summary's columns (the JSON documents left unread: a list
    of 200 snapshots read them in 0.1 s)."""
    get_machine(session, machine_id)
    q = (
        select(SnapshotRow)
        .where(SnapshotRow.machine_id == machine_id)
        .order_by(SnapshotRow.taken_at, SnapshotRow.id)
        .options(selectinload(SnapshotRow.revision))
    )
    if summary:
        q = q.options(load_only(*_SUMMARY))
    return list(session.scalars(q))


def find_snapshot(session: Session, snapshot_id: int) -> SnapshotRow | None:
    return session.get(SnapshotRow, snapshot_id)


def get_snapshot(session: Session, snapshot_id: int, path: str = "id") -> SnapshotRow:
    """The snapshot with its revision loaded; NotFound (at ``path``) otherwise."""
    row = get_or_404(session, SnapshotRow, snapshot_id, f"snapshot {snapshot_id}", path)
    _ = row.revision.number  # loaded for the answer
    return row


def snapshot_title(session: Session, snap: SnapshotRow) -> str:
    """How charts name a snapshot: 'FD-3, June impact test (2026-06-02)', the machine's
    name, the snapshot's label and its date (UTC)."""
    name = get_machine(session, snap.machine_id).name
    return f"{name}, {snap.label} ({utc(snap.taken_at):%Y-%m-%d})"


def delete_snapshot(session: Session, snapshot_id: int) -> None:
    session.delete(get_snapshot(session, snapshot_id))


def latest_snapshot(session: Session, machine_id: int, identified: bool) -> SnapshotRow | None:
    """The machine's latest snapshot (by taken_at), or its latest identified one."""
    # the id first, then the row: sorting whole rows (each with its modal results) made
    # this 95 ms at 200 snapshots, and every snapshot's status judgement calls it twice
    q = select(SnapshotRow.id).where(SnapshotRow.machine_id == machine_id)
    if identified:
        q = q.where(SnapshotRow.identification.is_not(None))
    order = (SnapshotRow.taken_at.desc(), SnapshotRow.id.desc())
    found = session.scalars(q.order_by(*order).limit(1)).first()
    return None if found is None else session.get(SnapshotRow, found)


def measured_snapshot_ids(session: Session, machine_id: int) -> list[int]:
    """The ids of a machine's snapshots that have measured data, in id order."""
    rows = session.execute(
        select(SnapshotRow.id, SnapshotRow.measured)
        .where(SnapshotRow.machine_id == machine_id)
        .order_by(SnapshotRow.id)
    )
    return [sid for sid, measured in rows if measured]  # JSON null or SQL NULL: none
