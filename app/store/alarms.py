"""Alarm limits per machine and each machine's stored status (ok | warning | alarm)."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.db.models import AlarmLimitRow, MachineRow, MachineStatusRow, utcnow
from app.errors import NotFound

from .rows import added, get_or_404


@dataclass(frozen=True)
class StatusChange:
    """A machine's status moved from ``previous`` to ``status`` (for the webhooks)."""

    machine_id: int
    machine_name: str
    previous: str
    status: str
    reasons: list[dict[str, Any]]
    at: datetime


def list_limits(session: Session, machine_id: int) -> list[AlarmLimitRow]:
    return list(
        session.scalars(
            select(AlarmLimitRow)
            .where(AlarmLimitRow.machine_id == machine_id)
            .order_by(AlarmLimitRow.id)
        )
    )


def add_limit(session: Session, row: AlarmLimitRow) -> AlarmLimitRow:
    return added(session, row)


def get_limit(session: Session, machine_id: int, limit_id: int) -> AlarmLimitRow:
    row = session.get(AlarmLimitRow, limit_id)
    if row is None or row.machine_id != machine_id:
        raise NotFound(f"limit {limit_id} of machine {machine_id} not found", "id")
    return row


def delete_limit(session: Session, machine_id: int, limit_id: int) -> None:
    session.delete(get_limit(session, machine_id, limit_id))


def get_status(session: Session, machine_id: int) -> MachineStatusRow | None:
    return session.get(MachineStatusRow, machine_id)


def statuses(session: Session) -> dict[int, MachineStatusRow]:
    """Every stored status, by machine id: one read."""
    return {row.machine_id: row for row in session.scalars(select(MachineStatusRow))}


def unjudged_machines(session: Session) -> list[int]:
    """The ids of the machines that have no stored status."""
    judged = select(MachineStatusRow.machine_id).where(MachineStatusRow.machine_id == MachineRow.id)
    return list(
        session.scalars(select(MachineRow.id).where(~judged.exists()).order_by(MachineRow.id))
    )


def write_status(
    session: Session, machine_id: int, status: str, reasons: list[dict[str, Any]]
) -> tuple[MachineStatusRow, StatusChange | None]:
    """Store the machine's status (in the caller's write transaction, the machine's row
    locked on PostgreSQL); the change when it differs from the stored one (a machine never
    evaluated counts as ok)."""
    machine = get_or_404(session, MachineRow, machine_id, f"machine {machine_id}", for_update=True)
    row = session.get(MachineStatusRow, machine_id)
    previous = row.status if row is not None else "ok"
    now = utcnow()
    if row is None:
        row = MachineStatusRow(machine_id=machine_id, status=status, reasons=reasons)
        session.add(row)
    elif row.status != status or row.reasons != reasons:
        row.status, row.reasons = status, reasons
    row.updated_at = now
    session.flush()
    change = (
        StatusChange(machine_id, machine.name, previous, status, reasons, now)
        if previous != status
        else None
    )
    return row, change
