"""The webhook dispatcher: sends the outbox's due events on a fixed pool of threads.

One dispatcher per app process (started and stopped with the app). Its loop reads the
events due (``webhook_events``: pending, ``next_attempt_at`` passed), takes each with a
lease (so several processes on one database never send one attempt twice while both
live, and an attempt lost with a killed process is made again after the lease) and hands
it to one of ``WEBHOOK_WORKERS`` threads. Each attempt is recorded (a webhook_deliveries
row: time, HTTP status, outcome) with the event's new state: delivered on a 2xx; failed
when refused or out of attempts; else pending again after ``WEBHOOK_BACKOFF_S`` × 2ⁿ⁻¹.
A status change wakes the loop at once; otherwise it reads the outbox at the next retry
due, at most ``WEBHOOK_POLL_S`` apart, so events written by other processes (job
workers) and pending ones found at start are sent too. Delivery is at least once:
receivers de-duplicate on ``X-Event-Id``.
"""

from __future__ import annotations

import itertools
import logging
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime, timedelta

from app.config import Settings
from app.db.models import WebhookDeliveryRow, utcnow
from app.db.session import SessionFactory, write_transaction
from app.store import webhooks as store

from . import webhooks
from .webhooks_egress import Outcome, deliver

log = logging.getLogger("app.webhooks")

Clock = Callable[[], datetime]

_registry: set[Dispatcher] = set()
_registry_lock = threading.Lock()
_numbers = itertools.count(1)


def lease_s(settings: Settings) -> float:
    """How long a claimed attempt keeps its event from other dispatchers, s."""
    return max(60.0, 4 * settings.webhook_timeout_s)


class Dispatcher:
    """Sends the outbox of one database; ``clock`` (UTC now) is for tests of retries."""

    def __init__(self, factory: SessionFactory, settings: Settings, clock: Clock = utcnow):
        self.factory, self.settings, self.clock = factory, settings, clock
        #: the prefix of this dispatcher's thread names
        self.name = f"webhook-{next(_numbers)}"
        self._pool = ThreadPoolExecutor(settings.webhook_workers, thread_name_prefix=self.name)
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._lock = threading.Condition()  # guards _inflight; notified as attempts end
        self._inflight: set[int] = set()
        self._thread = threading.Thread(target=self._loop, name=self.name, daemon=True)

    def start(self) -> Dispatcher:
        with _registry_lock:
            _registry.add(self)
        self._thread.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        """The loop ended, and the attempts under way given ``timeout`` s to finish and be
        recorded (one that does not is made again after its lease); events not yet taken
        stay pending in the database for the next start."""
        with _registry_lock:
            _registry.discard(self)
        self._stop.set()
        self._wake.set()
        if self._thread.is_alive():
            self._thread.join(timeout)
        with self._lock:
            self._lock.wait_for(lambda: not self._inflight, timeout)
        self._pool.shutdown(wait=False)

    def wake(self) -> None:
        self._wake.set()

    def idle(self) -> bool:
        """Nothing under way and nothing pending in the outbox."""
        with self._lock:
            if self._inflight:
                return False
        with self.factory() as session, session.begin():
            return store.pending_count(session) == 0

    # ------------------------------------------------------------------ the loop

    def _loop(self) -> None:
        while not self._stop.is_set():
            wait = self.settings.webhook_poll_s
            try:
                wait = min(wait, self._dispatch())
            except Exception:  # a database away for a moment: logged, tried again
                log.exception("webhook dispatcher: reading the outbox failed")
            self._wake.wait(max(wait, 0.005))
            self._wake.clear()

    def _dispatch(self) -> float:
        """Take the due events the pool has room for; the seconds until the next is due."""
        now = self.clock()
        with self._lock:
            room = self.settings.webhook_workers - len(self._inflight)
            skip = set(self._inflight)
        if room <= 0:
            return self.settings.webhook_poll_s  # a finished attempt wakes the loop
        with self.factory() as session, session.begin():
            due = [e.id for e in store.due_events(session, now, room, skip)]
        for pk in due:
            self._take(pk, now)
        with self.factory() as session, session.begin():
            nxt = store.next_due(session)
        return self.settings.webhook_poll_s if nxt is None else (nxt - now).total_seconds()

    def _take(self, pk: int, now: datetime) -> None:
        until = now + timedelta(seconds=lease_s(self.settings))
        with self.factory() as session, write_transaction(session):
            if not store.claim_event(session, pk, now, until):
                return  # another dispatcher took it
        with self._lock:
            self._inflight.add(pk)
        self._pool.submit(self._run, pk)

    def _run(self, pk: int) -> None:
        try:
            self._attempt(pk)
        except Exception:  # a broken database or the like: logged, the lease retries it
            log.exception("webhook delivery failed")
        finally:
            with self._lock:
                self._inflight.discard(pk)
                self._lock.notify_all()
            self._wake.set()

    # -------------------------------------------------------------- one attempt

    def _attempt(self, pk: int) -> None:
        """One POST of the event, recorded with the event's next state."""
        with self.factory() as session, session.begin():
            event = store.get_event(session, pk)
            hook = store.get_hook_or_none(session, event.webhook_id) if event else None
            if event is None or hook is None:
                return  # the hook was deleted meanwhile (its events with it)
            url, secret, attempt = hook.url, hook.secret, event.attempts + 1
            event_id, body = event.event_id, event.body.encode()
        outcome = deliver(
            url,
            body,
            webhooks.headers(secret, event_id, body, attempt),
            self.settings.webhook_allowed_networks,
            self.settings.webhook_timeout_s,
        )
        self._record(pk, attempt, outcome)

    def _record(self, pk: int, attempt: int, outcome: Outcome) -> None:
        now = self.clock()
        with self.factory() as session, write_transaction(session):
            event = store.get_event(session, pk)
            if event is None:
                return  # deleted with its hook during the attempt
            store.add_delivery(
                session,
                WebhookDeliveryRow(
                    webhook_id=event.webhook_id,
                    event_id=event.event_id,
                    machine_id=event.machine_id,
                    attempt=attempt,
                    body=event.body,
                    status_code=outcome.status_code,
                    ok=outcome.ok,
                    error=outcome.error,
                    at=now,
                ),
            )
            event.attempts = attempt
            if outcome.ok:
                event.state = "delivered"
            elif outcome.final or attempt >= self.settings.webhook_max_attempts:
                event.state = "failed"
            else:
                delay = self.settings.webhook_backoff_s * 2 ** (attempt - 1)
                event.next_attempt_at = now + timedelta(seconds=delay)


def wake() -> None:
    """Every dispatcher of this process reads its outbox now (an event was written)."""
    with _registry_lock:
        running = list(_registry)
    for dispatcher in running:
        dispatcher.wake()


def wait_idle(timeout: float) -> bool:
    """Wait until every dispatcher of this process has nothing under way or pending
    (True), or ``timeout`` s passed (False); polled."""
    deadline = time.monotonic() + timeout
    while True:
        with _registry_lock:
            running = list(_registry)
        if all(d.idle() for d in running):
            return True
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
