"""Webhooks and the record of their delivery attempts."""

from __future__ import annotations

from sqlalchemy import or_, select
from sqlalchemy.orm import Session

from app.db.models import WebhookDeliveryRow, WebhookRow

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
