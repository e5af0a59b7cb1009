"""A machine's status re-judged: evaluated, stored, and a change sent to the webhooks.

:func:`update_status` is the one place a status is judged. Every use case that changes one
of its inputs ends there: a snapshot created, deleted or given measured data, an
identification stored, a measurement or running upload, a limit added, replaced or
removed; and start-up judges the machines that have never been (a seeded history, a
database from before). Reads (:func:`read_status`, the fleet) only read: a GET writes
nothing and fires no webhook."""

from __future__ import annotations

import logging
from datetime import datetime

from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import AlarmLimitRow, MachineStatusRow
from app.db.session import SessionFactory
from app.dynamics import ModelError
from app.errors import ServiceError
from app.schemas.alarms import LimitIn
from app.store import alarms as store
from app.store.machines import get_machine

from . import alarms, webhooks, webhooks_outbox

log = logging.getLogger("app.status")


def update_status(
    session: Session, settings: Settings, factory: SessionFactory, machine_id: int
) -> MachineStatusRow:
    """Re-judge the machine's status on its current inputs and store it; a change is
    written to the webhooks' outbox with it, and the dispatchers woken."""
    row, change = alarms.refresh(session, settings, machine_id, on_change=webhooks.enqueue)
    if change is not None:
        webhooks_outbox.wake()
    return row


def unjudged(machine_id: int, since: datetime) -> MachineStatusRow:
    """The status of a machine never judged (no input was ever stored): ok, no reasons.
    Not added to any session: nothing is written."""
    return MachineStatusRow(machine_id=machine_id, status="ok", reasons=[], updated_at=since)


def read_status(session: Session, machine_id: int) -> MachineStatusRow:
    """The machine's stored status (NotFound: no machine); reads only."""
    with session.begin():
        machine = get_machine(session, machine_id)
        row = store.get_status(session, machine_id)
        return row if row is not None else unjudged(machine_id, machine.created_at)


def judge_unjudged(factory: SessionFactory, settings: Settings) -> int:
    """Judge every machine that has no stored status (at start-up: the seeded demo
    history, or a database whose statuses were only ever judged on reads); how many."""
    judged = 0
    with factory() as session:
        with session.begin():
            ids = store.unjudged_machines(session)
        for machine_id in ids:
            try:
                update_status(session, settings, factory, machine_id)
                judged += 1
            except (ServiceError, ModelError) as err:  # deleted meanwhile, over a budget
                log.warning("status of machine %d not judged at start-up: %s", machine_id, err)
    return judged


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
