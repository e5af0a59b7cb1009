"""A machine's status re-judged: evaluated, stored, and a change sent to the webhooks. Every
use case that can change the status (identification, running records, limits) ends here."""

from __future__ import annotations

from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import AlarmLimitRow, MachineStatusRow
from app.db.session import SessionFactory
from app.schemas.alarms import LimitIn

from . import alarms, webhooks, webhooks_outbox


def update_status(
    session: Session, settings: Settings, factory: SessionFactory, machine_id: int
) -> MachineStatusRow:
    """Re-evaluate the machine's status; a change is written to the webhooks' outbox with
    it, and the dispatchers woken."""
    row, change = alarms.refresh(session, settings, machine_id, on_change=webhooks.enqueue)
    if change is not None:
        webhooks_outbox.wake()
    return row


def add_limit(
    session: Session,
    settings: Settings,
    factory: SessionFactory,
    machine_id: int,
    req: LimitIn,
    actor: str,
) -> AlarmLimitRow:
    """A new alarm limit, then the machine's status re-judged against it."""
    row = alarms.create_limit(session, machine_id, req, actor)
    update_status(session, settings, factory, machine_id)
    return row


def replace_limit(
    session: Session,
    settings: Settings,
    factory: SessionFactory,
    machine_id: int,
    limit_id: int,
    req: LimitIn,
    actor: str,
) -> AlarmLimitRow:
    """An alarm limit replaced, then the machine's status re-judged."""
    row = alarms.update_limit(session, machine_id, limit_id, req, actor)
    update_status(session, settings, factory, machine_id)
    return row


def remove_limit(
    session: Session, settings: Settings, factory: SessionFactory, machine_id: int, limit_id: int
) -> None:
    """An alarm limit removed, then the machine's status re-judged without it."""
    alarms.delete_limit(session, machine_id, limit_id)
    update_status(session, settings, factory, machine_id)
