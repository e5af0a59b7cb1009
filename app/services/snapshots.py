"""Condition snapshots: a machine's revision with element factors and its modal results."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import RevisionRow, SnapshotRow, utcnow
from app.dynamics import ModelError, apply_condition
from app.dynamics.identify import Measured
from app.schemas import SnapshotCreate

from .analysis import exact_modal
from .common import validated
from .errors import NotFound
from .machines import get_machine, get_revision
from .measured import parse_measured_csv


def create_snapshot(
    session: Session, settings: Settings, machine_id: int, req: SnapshotCreate, created_by: str
) -> SnapshotRow:
    """Compute the modal results (exact) of the machine in the condition and store both;
    ``created_by`` is the audit label (it also signs the measured data given with it).
    Nothing is stored when any step fails (NotFound if the machine went meanwhile)."""
    with session.begin():
        rev = get_revision(session, machine_id, req.revision)
        revision_id, definition = rev.id, rev.definition
    condition = req.condition_dict()
    measured = req.measured_dict()
    baseline = validated(definition, settings)
    if req.measured_csv is not None:
        if measured is not None:
            raise ModelError.single("measured_csv", "give measured or measured_csv, not both")
        measured = parse_measured_csv(req.measured_csv)
        Measured.from_dict(measured, baseline)  # a measurement identification can use
    effective = apply_condition(baseline, condition)
    results = exact_modal(session, settings, effective)
    with session.begin():
        row = insert_snapshot(
            session, machine_id, revision_id, req, condition, measured, results, created_by
        )
    return row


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
    if session.get(RevisionRow, revision_id) is None:
        raise NotFound(f"machine {machine_id} not found", "id")
    taken_at = _utc(req.taken_at or utcnow())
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
        measured_at=_utc(req.measured_at or taken_at) if measured is not None else None,
    )
    session.add(row)
    try:
        session.flush()
    except IntegrityError:  # the machine went between the check and the insert
        raise NotFound(f"machine {machine_id} not found", "id") from None
    _ = row.revision.number  # loaded for the answer
    return row


def _utc(t: datetime) -> datetime:
    """A naive time read as UTC."""
    return t.replace(tzinfo=UTC) if t.tzinfo is None else t


def list_snapshots(session: Session, machine_id: int) -> list[SnapshotRow]:
    with session.begin():
        get_machine(session, machine_id)
        rows = list(
            session.scalars(
                select(SnapshotRow)
                .where(SnapshotRow.machine_id == machine_id)
                .order_by(SnapshotRow.taken_at, SnapshotRow.id)
            )
        )
        for row in rows:
            _ = row.revision.number
        return rows


def _snapshot(session: Session, snapshot_id: int) -> SnapshotRow:
    row = session.get(SnapshotRow, snapshot_id)
    if row is None:
        raise NotFound(f"snapshot {snapshot_id} not found", "id")
    return row


def get_snapshot(session: Session, snapshot_id: int) -> SnapshotRow:
    with session.begin():
        row = _snapshot(session, snapshot_id)
        _ = row.revision.number  # loaded for the answer
        return row


def delete_snapshot(session: Session, snapshot_id: int) -> None:
    with session.begin():
        session.delete(_snapshot(session, snapshot_id))
