"""Webhooks: a JSON POST to configured URLs when a machine's status changes.

Each body is signed with the hook's secret: ``X-Signature-256: sha256=<hex>`` where hex
is HMAC-SHA256(secret, raw body bytes). Deliveries run on a background thread (never on
the request's path), up to ``WEBHOOK_MAX_ATTEMPTS`` attempts with the wait doubling from
``WEBHOOK_BACKOFF_S``; any 2xx answer ends them; every attempt is recorded.

Outbound URL safety: only ``http`` and ``https`` URLs with a host and no user info are
accepted; redirects are not followed (a 3xx counts as a failed attempt); only admins
configure hooks. The service calls whatever host an admin names, internal ones
included: restrict egress at the network when that matters.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import logging
import secrets
import threading
import time
import urllib.error
import urllib.request
import uuid
from collections.abc import Callable
from typing import Any
from urllib.parse import urlsplit

from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import WebhookDeliveryRow, WebhookRow
from app.dynamics import ModelError
from app.schemas.alarms import WebhookIn
from app.store import webhooks as store
from app.store.alarms import StatusChange
from app.store.machines import get_machine

log = logging.getLogger("app.webhooks")

SIGNATURE_HEADER = "X-Signature-256"
EVENT = "machine.status_changed"

# one daemon thread per (event, hook): a stopping process does not wait for a receiver's
# retries (pending deliveries are then lost; the delivery log shows the attempts made)
_pending: set[threading.Thread] = set()
_lock = threading.Lock()
_idle = threading.Condition(_lock)


def sign(secret: str, body: bytes) -> str:
    """The signature header's value: ``sha256=`` + hex HMAC-SHA256 of the body."""
    return "sha256=" + hmac.new(secret.encode(), body, hashlib.sha256).hexdigest()


def check_url(url: str) -> str:
    """The URL if it is http(s) with a host and no user info; ModelError otherwise."""
    try:
        parts = urlsplit(url.strip())
    except ValueError:
        raise ModelError.single("url", "is not a valid URL") from None
    if parts.scheme not in ("http", "https"):
        raise ModelError.single("url", "must be an http:// or https:// URL")
    if not parts.hostname:
        raise ModelError.single("url", "must name a host")
    if parts.username or parts.password:
        raise ModelError.single("url", "must not hold user info (put credentials in the secret)")
    if parts.fragment:
        raise ModelError.single("url", "must not have a #fragment")
    try:
        _ = parts.port
    except ValueError:
        raise ModelError.single("url", "has an invalid port") from None
    return url.strip()


# -------------------------------------------------------------------------- the hooks


def create_hook(session: Session, req: WebhookIn, actor: str) -> WebhookRow:
    url = check_url(req.url)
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
    with session.begin():
        store.delete_hook(session, hook_id)


def deliveries(session: Session, hook_id: int) -> list[WebhookDeliveryRow]:
    """Every delivery attempt to the hook, oldest first."""
    with session.begin():
        return store.deliveries(session, hook_id)


# ------------------------------------------------------------------------- delivering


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


class _NoRedirect(urllib.request.HTTPRedirectHandler):
    def redirect_request(self, *args: Any, **kwargs: Any) -> None:
        return None  # a 3xx is an answer, not a new URL to call


_opener = urllib.request.build_opener(_NoRedirect)


def _post(url: str, body: bytes, headers: dict[str, str], timeout: float) -> tuple[int | None, str]:
    """(HTTP status or None, error text) of one POST."""
    req = urllib.request.Request(url, data=body, headers=headers, method="POST")
    try:
        with _opener.open(req, timeout=timeout) as res:
            return int(res.status), ""
    except urllib.error.HTTPError as err:
        return int(err.code), f"HTTP {err.code} {err.reason}"
    except (urllib.error.URLError, OSError, ValueError) as err:
        reason = getattr(err, "reason", err)
        return None, f"no answer: {reason}"


def _deliver(
    factory: Callable[[], Session],
    settings: Settings,
    hook_id: int,
    url: str,
    secret: str,
    machine_id: int,
    event_id: str,
    body: bytes,
) -> None:
    """Attempts with exponential backoff until a 2xx or the attempts run out; each recorded."""
    delay = settings.webhook_backoff_s
    for attempt in range(1, settings.webhook_max_attempts + 1):
        headers = {
            "Content-Type": "application/json",
            "User-Agent": "machine-vibration-webhooks/1",
            SIGNATURE_HEADER: sign(secret, body),
            "X-Webhook-Event": EVENT,
            "X-Webhook-Delivery": event_id,
            "X-Webhook-Attempt": str(attempt),
        }
        code, error = _post(url, body, headers, settings.webhook_timeout_s)
        ok = code is not None and 200 <= code < 300
        if code is not None and not ok and not error:
            error = f"HTTP {code}"
        with factory() as session, session.begin():
            if not store.hook_exists(session, hook_id):
                return  # the hook was deleted meanwhile
            store.add_delivery(
                session,
                WebhookDeliveryRow(
                    webhook_id=hook_id,
                    event_id=event_id,
                    machine_id=machine_id,
                    attempt=attempt,
                    body=body.decode(),
                    status_code=code,
                    ok=ok,
                    error=error,
                ),
            )
        if ok:
            return
        if attempt < settings.webhook_max_attempts:
            time.sleep(delay)
            delay *= 2


def notify(factory: Callable[[], Session], settings: Settings, change: StatusChange) -> int:
    """Queue the change for every hook of its machine and every deployment-wide hook;
    the number of hooks queued. Returns at once: delivery runs in the background."""
    with factory() as session, session.begin():
        hooks = store.hooks_for(session, change.machine_id)
    for hook_id, url, secret in hooks:
        event_id = uuid.uuid4().hex
        body = event_body(change, event_id)
        args = (factory, settings, hook_id, url, secret, change.machine_id, event_id, body)
        thread = threading.Thread(target=_run, args=args, name="webhook", daemon=True)
        with _lock:
            _pending.add(thread)
        thread.start()
    return len(hooks)


def _run(*args: Any) -> None:
    try:
        _deliver(*args)
    except Exception:  # a broken database or the like: logged, never lost silently
        log.exception("webhook delivery failed")
    finally:
        with _idle:
            _pending.discard(threading.current_thread())
            _idle.notify_all()


def wait_idle(timeout: float) -> bool:
    """Wait until every queued delivery has finished (True) or ``timeout`` s passed."""
    with _idle:
        return _idle.wait_for(lambda: not _pending, timeout=timeout)
