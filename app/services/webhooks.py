"""Webhooks: a JSON POST to configured URLs when a machine's status changes.

Each body is signed with the hook's secret: ``X-Signature-256: sha256=<hex>`` where hex
is HMAC-SHA256(secret, raw body bytes). A status change writes one event per hook into
the outbox (``webhook_events``) in the same transaction as the status itself; the
dispatcher (:mod:`app.services.webhooks_outbox`) sends it, never on the request's path,
up to ``WEBHOOK_MAX_ATTEMPTS`` attempts with the wait doubling from
``WEBHOOK_BACKOFF_S``; each event carries an ``X-Event-Id`` that every retry repeats.

Outbound safety (:mod:`app.services.webhooks_egress`): http(s) URLs only, without user
info or control characters; a URL naming a refused address (loopback, link-local,
metadata, …) literally is refused here, and every delivery checks the resolved address.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import secrets
import uuid

from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import WebhookDeliveryRow, WebhookEventRow, WebhookRow, utcnow
from app.schemas.alarms import WebhookIn
from app.store import webhooks as store
from app.store.alarms import StatusChange
from app.store.machines import get_machine

from .webhooks_egress import check_registration

SIGNATURE_HEADER = "X-Signature-256"
EVENT_ID_HEADER = "X-Event-Id"
EVENT = "machine.status_changed"


def sign(secret: str, body: bytes) -> str:
    """The signature header's value: ``sha256=`` + hex HMAC-SHA256 of the body."""
    return "sha256=" + hmac.new(secret.encode(), body, hashlib.sha256).hexdigest()


def check_url(url: str, settings: Settings) -> str:
    """The URL (spaces around it dropped) if a hook may be registered on it; ModelError
    on ``url`` naming the rule otherwise."""
    url = url.strip(" ")
    check_registration(url, settings.webhook_allowed_networks)
    return url


# -------------------------------------------------------------------------- the hooks


def create_hook(session: Session, settings: Settings, req: WebhookIn, actor: str) -> WebhookRow:
    """A new hook (its URL checked first: a refused one writes nothing)."""
    url = check_url(req.url, settings)
    with session.begin():
        if req.machine_id is not None:
            get_machine(session, req.machine_id)
        row = WebhookRow(
            url=url,
            machine_id=req.machine_id,
            secret=req.secret or secrets.token_hex(32),
            created_by=actor,
        )
        return store.add_hook(session, row)


def list_hooks(session: Session) -> list[WebhookRow]:
    with session.begin():
        return store.list_hooks(session)


def delete_hook(session: Session, hook_id: int) -> None:
    """The hook gone, with its events still to be sent."""
    with session.begin():
        store.delete_hook(session, hook_id)


def deliveries(session: Session, hook_id: int) -> list[WebhookDeliveryRow]:
    """Every delivery attempt to the hook, oldest first."""
    with session.begin():
        return store.deliveries(session, hook_id)


# ----------------------------------------------------------------------------- events


def event_body(change: StatusChange, event_id: str) -> bytes:
    """The JSON body of a status change (compact, UTF-8; it is signed exactly as sent)."""
    doc = {
        "event": EVENT,
        "event_id": event_id,
        "machine": {"id": change.machine_id, "name": change.machine_name},
        "previous_status": change.previous,
        "status": change.status,
        "reasons": change.reasons,
        "changed_at": change.at.isoformat(),
    }
    return json.dumps(doc, separators=(",", ":"), ensure_ascii=False).encode()


def enqueue(session: Session, change: StatusChange) -> int:
    """One outbox event per hook of the machine and per deployment-wide hook, in the
    caller's transaction (the status change's); the number written."""
    hooks = store.hooks_for(session, change.machine_id)
    now = utcnow()
    for hook_id, _url, _secret in hooks:
        event_id = uuid.uuid4().hex
        store.add_event(
            session,
            WebhookEventRow(
                webhook_id=hook_id,
                event_id=event_id,
                machine_id=change.machine_id,
                body=event_body(change, event_id).decode(),
                state="pending",
                attempts=0,
                next_attempt_at=now,
                created_at=now,
            ),
        )
    return len(hooks)


def headers(secret: str, event_id: str, body: bytes, attempt: int) -> dict[str, str]:
    """The headers of one attempt: the signature, the event's id (the same on every
    retry: receivers de-duplicate on it) and the attempt's number."""
    return {
        "Content-Type": "application/json",
        "User-Agent": "machine-vibration-webhooks/1",
        SIGNATURE_HEADER: sign(secret, body),
        EVENT_ID_HEADER: event_id,
        "X-Webhook-Event": EVENT,
        "X-Webhook-Delivery": event_id,
        "X-Webhook-Attempt": str(attempt),
    }
