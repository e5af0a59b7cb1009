"""A machine's status re-judged: evaluated, stored, and a change sent to the webhooks. Every
use case that can change the status (identification, running records, limits) ends here."""

from __future__ import annotations

from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import MachineStatusRow
from app.db.session import SessionFactory

from . import alarms, webhooks


def update_status(
    session: Session, settings: Settings, factory: SessionFactory, machine_id: int
) -> MachineStatusRow:
    """Re-evaluate the machine's status; a change is queued to the webhooks."""
    row, change = alarms.refresh(session, settings, machine_id)
    if change is not None:
        webhooks.notify(factory, settings, change)
    return row
