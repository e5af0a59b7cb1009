"""Condition snapshots: a machine's revision with element factors and its modal results."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import SnapshotRow
from app.db.session import SessionFactory
from app.dynamics import ModelError, apply_condition
from app.dynamics.identify import Measured
from app.schemas import SnapshotCreate
from app.store import snapshots
from app.store.machines import get_revision, machine_of

from .analysis import exact_modal
from .condition import set_measured
from .measured import parse_measured_csv
from .status import update_status


def create_snapshot(
    session: Session,
    settings: Settings,
    factory: SessionFactory,
    machine_id: int,
    req: SnapshotCreate,
    created_by: str,
) -> SnapshotRow:
    """Compute the modal results (exact) of the machine in the condition and store both,
    then re-judge the machine's status (the latest snapshot is one of its inputs);
    ``created_by`` is the audit label (it also signs the measured data given with it).
    Nothing is stored when any step fails (NotFound if the machine went meanwhile)."""
    with session.begin():
        rev = get_revision(session, machine_id, req.revision)
    condition = req.condition_dict()
    measured = req.measured_dict()
    baseline = machine_of(session, rev, settings)
    if req.measured_csv is not None:
        if measured is not None:
            raise ModelError.single("measured_csv", "give measured or measured_csv, not both")
        measured = parse_measured_csv(req.measured_csv)
        Measured.from_dict(measured, baseline)  # a measurement identification can use
    effective = apply_condition(baseline, condition)
    results = exact_modal(session, settings, effective)
    with session.begin():
        row = snapshots.insert_snapshot(
            session, machine_id, rev.id, req, condition, measured, results, created_by
        )
    update_status(session, settings, factory, machine_id)
    return row


def list_snapshots(session: Session, machine_id: int) -> list[SnapshotRow]:
    """A machine's snapshots by taken_at, summary columns only (see the store)."""
    with session.begin():
        return snapshots.list_snapshots(session, machine_id, summary=True)


def get_snapshot(session: Session, snapshot_id: int) -> SnapshotRow:
    with session.begin():
        return snapshots.get_snapshot(session, snapshot_id)


def delete_snapshot(
    session: Session, settings: Settings, factory: SessionFactory, snapshot_id: int
) -> None:
    """Delete a snapshot (its measurements with it), then re-judge its machine's status."""
    with session.begin():
        machine_id = snapshots.get_snapshot(session, snapshot_id).machine_id
        snapshots.delete_snapshot(session, snapshot_id)
    update_status(session, settings, factory, machine_id)


def store_measured(
    session: Session, settings: Settings, factory: SessionFactory, *args: Any, **options: Any
) -> SnapshotRow:
    """Measured data stored with a snapshot: :func:`app.services.condition.set_measured`
    with ``args`` and ``options`` (snapshot id, data, signer; measured_at, overwrite),
    then its machine's status re-judged."""
    row = set_measured(session, settings, *args, **options)
    update_status(session, settings, factory, row.machine_id)
    return row
