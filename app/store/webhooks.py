"""Webhooks, their outbox of events to deliver, and the record of every attempt."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import CursorResult, func, or_, select, update
from sqlalchemy.orm import Session

from app.db.models import WebhookDeliveryRow, WebhookEventRow, WebhookRow

from .rows import added, get_or_404


def add_hook(session: Session, row: WebhookRow) -> WebhookRow:
    return added(session, row)


def list_hooks(session: Session) -> list[WebhookRow]:
    return list(session.scalars(select(WebhookRow).order_by(WebhookRow.id)))


def get_hook(session: Session, hook_id: int) -> WebhookRow:
    return get_or_404(session, WebhookRow, hook_id, f"webhook {hook_id}")


def hook_exists(session: Session, hook_id: int) -> bool:
    return session.get(WebhookRow, hook_id) is not None


def delete_hook(session: Session, hook_id: int) -> None:
    session.delete(get_hook(session, hook_id))


def hooks_for(session: Session, machine_id: int) -> list[tuple[int, str, str]]:
    """(id, url, secret) of every hook of the machine and every deployment-wide hook."""
    return [
        (h.id, h.url, h.secret)
        for h in session.scalars(
            select(WebhookRow).where(
                or_(WebhookRow.machine_id.is_(None), WebhookRow.machine_id == machine_id)
            )
        )
    ]


def deliveries(session: Session, hook_id: int) -> list[WebhookDeliveryRow]:
    """Every delivery attempt to the hook, oldest first (NotFound: no such hook)."""
    get_hook(session, hook_id)
    return list(
        session.scalars(
            select(WebhookDeliveryRow)
            .where(WebhookDeliveryRow.webhook_id == hook_id)
            .order_by(WebhookDeliveryRow.id)
        )
    )


def add_delivery(session: Session, row: WebhookDeliveryRow) -> None:
    session.add(row)


# ----------------------------------------------------------------------------- outbox


def add_event(session: Session, row: WebhookEventRow) -> None:
    """An event to deliver, in the caller's transaction (the status change's)."""
    session.add(row)


def due_events(
    session: Session, now: datetime, limit: int, skip: set[int]
) -> list[WebhookEventRow]:
    """Up to ``limit`` pending events due at ``now``, the longest-waiting first; ids in
    ``skip`` (attempts under way) left out."""
    query = (
        select(WebhookEventRow)
        .where(WebhookEventRow.state == "pending", WebhookEventRow.next_attempt_at <= now)
        .order_by(WebhookEventRow.next_attempt_at, WebhookEventRow.id)
        .limit(limit)
    )
    if skip:
        query = query.where(WebhookEventRow.id.not_in(skip))
    return list(session.scalars(query))


def claim_event(session: Session, event_pk: int, now: datetime, until: datetime) -> bool:
    """Take the due event for one attempt: its next_attempt_at moves to ``until`` (the
    lease: should this process die, another picks it up then). False: another dispatcher
    took it first, or it is no longer due."""
    result = session.execute(
        update(WebhookEventRow)
        .where(
            WebhookEventRow.id == event_pk,
            WebhookEventRow.state == "pending",
            WebhookEventRow.next_attempt_at <= now,
        )
        .values(next_attempt_at=until)
    )
    assert isinstance(result, CursorResult)
    return result.rowcount == 1


def get_event(session: Session, event_pk: int) -> WebhookEventRow | None:
    return session.get(WebhookEventRow, event_pk)


def get_hook_or_none(session: Session, hook_id: int) -> WebhookRow | None:
    return session.get(WebhookRow, hook_id)


def next_due(session: Session) -> datetime | None:
    """When the earliest pending event is due (None: nothing pending)."""
    return session.scalar(
        select(func.min(WebhookEventRow.next_attempt_at)).where(WebhookEventRow.state == "pending")
    )


def pending_count(session: Session) -> int:
    """Events still to be delivered (due or waiting for a retry)."""
    n = session.scalar(
        select(func.count()).select_from(WebhookEventRow).where(WebhookEventRow.state == "pending")
    )
    return int(n or 0)


def events(session: Session, hook_id: int) -> list[WebhookEventRow]:
    """The hook's events, oldest first."""
    return list(
        session.scalars(
            select(WebhookEventRow)
            .where(WebhookEventRow.webhook_id == hook_id)
            .order_by(WebhookEventRow.id)
        )
    )
