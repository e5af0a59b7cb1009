"""The webhook dispatcher (app/services/webhooks_outbox.py) on a real database and a local
receiver: X-Event-Id is stable across retries, a pending retry and an attempt lost with
its process survive a restart (a new dispatcher on the same database sends them), a
refused address is one final attempt, and 100 events use a bounded number of threads."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from datetime import timedelta
from typing import Any

import pytest

from app.config import Settings
from app.db.models import WebhookRow, utcnow
from app.db.session import SessionFactory, make_engine, make_session_factory
from app.services import webhooks, webhooks_outbox
from app.services.webhooks_outbox import Dispatcher
from app.store import webhooks as store
from app.store.alarms import StatusChange
from tests.webhook_receiver import LOOPBACK, Receiver, receiving, until


@pytest.fixture
def factory(database_url: str) -> Iterator[SessionFactory]:
    engine = make_engine(database_url)
    yield make_session_factory(engine)
    engine.dispose()


@pytest.fixture
def receiver() -> Iterator[Receiver]:
    with receiving() as r:
        yield r


def settings(**kw: Any) -> Settings:
    base: dict[str, Any] = {
        "webhook_allowed_networks": LOOPBACK,
        "webhook_backoff_s": 0.01,
        "webhook_max_attempts": 3,
        "webhook_poll_s": 0.05,
    }
    return Settings(**(base | kw))


def add_hook(factory: SessionFactory, url: str) -> int:
    with factory() as session, session.begin():
        return store.add_hook(session, WebhookRow(url=url, machine_id=1, secret="s" * 32)).id


def change(n: int = 0) -> StatusChange:
    previous, status = ("ok", "alarm") if n % 2 == 0 else ("alarm", "ok")
    return StatusChange(1, "FD-3", previous, status, [], utcnow())


def enqueue(factory: SessionFactory, n: int = 1) -> None:
    with factory() as session, session.begin():
        for i in range(n):
            webhooks.enqueue(session, change(i))
    webhooks_outbox.wake()


def attempts(factory: SessionFactory, hook_id: int) -> list[tuple[int, int | None, bool]]:
    with factory() as session, session.begin():
        return [(d.attempt, d.status_code, d.ok) for d in store.deliveries(session, hook_id)]


def states(factory: SessionFactory, hook_id: int) -> list[tuple[str, int]]:
    with factory() as session, session.begin():
        return [(e.state, e.attempts) for e in store.events(session, hook_id)]


@pytest.fixture
def dispatchers() -> Iterator[list[Dispatcher]]:
    """Dispatchers the test starts, stopped after it."""
    started: list[Dispatcher] = []
    yield started
    for d in started:
        d.stop()


def test_a_retry_repeats_the_event_id_and_the_signature(factory, receiver, dispatchers):
    hook = add_hook(factory, receiver.url)
    receiver.codes = [500]
    dispatchers.append(Dispatcher(factory, settings()).start())
    enqueue(factory)
    until(lambda: states(factory, hook) == [("delivered", 2)])
    assert attempts(factory, hook) == [(1, 500, False), (2, 200, True)]
    first, again = receiver.requests
    assert first.headers["X-Event-Id"] == again.headers["X-Event-Id"]
    assert first.headers["X-Signature-256"] == again.headers["X-Signature-256"]
    assert first.headers["X-Signature-256"] == webhooks.sign("s" * 32, first.body)
    assert (first.headers["X-Webhook-Attempt"], again.headers["X-Webhook-Attempt"]) == ("1", "2")


def test_a_pending_retry_survives_a_restart(factory, receiver, dispatchers):
    """The first process makes attempt 1 (a 500) and stops with the retry an hour away;
    a new dispatcher on the same database, an hour later, makes attempt 2."""
    hook = add_hook(factory, receiver.url)
    receiver.codes = [500]
    first = Dispatcher(factory, settings(webhook_backoff_s=3600)).start()
    dispatchers.append(first)
    enqueue(factory)
    until(lambda: states(factory, hook) == [("pending", 1)])
    first.stop()
    later = lambda: utcnow() + timedelta(hours=1, minutes=1)  # noqa: E731
    dispatchers.append(Dispatcher(factory, settings(), clock=later).start())
    until(lambda: states(factory, hook) == [("delivered", 2)])
    assert attempts(factory, hook) == [(1, 500, False), (2, 200, True)]
    ids = {r.headers["X-Event-Id"] for r in receiver.requests}
    assert len(receiver.requests) == 2 and len(ids) == 1


def test_an_attempt_lost_with_its_process_is_made_after_the_lease(factory, receiver, dispatchers):
    """An event claimed by a process that died mid-attempt is not sent again while the
    lease runs, and is sent (as attempt 1, nothing was recorded) once it has run out."""
    hook = add_hook(factory, receiver.url)
    with factory() as session, session.begin():
        webhooks.enqueue(session, change())
    now = utcnow()
    with factory() as session, session.begin():
        (event,) = store.due_events(session, now, 10, set())
        until_ = now + timedelta(seconds=webhooks_outbox.lease_s(settings()))
        assert store.claim_event(session, event.id, now, until_)
    early = Dispatcher(factory, settings())  # not started: one pass of its loop, here
    dispatchers.append(early)
    wait = early._dispatch()
    assert receiver.requests == [] and wait > 30  # leased: due again at the lease's end
    after = lambda: utcnow() + timedelta(minutes=10)  # noqa: E731
    dispatchers.append(Dispatcher(factory, settings(), clock=after).start())
    until(lambda: states(factory, hook) == [("delivered", 1)])
    assert attempts(factory, hook) == [(1, 200, True)]


def test_a_refused_address_is_one_final_attempt(factory, dispatchers):
    hook = add_hook(factory, "http://127.0.0.1:9/hook")
    dispatchers.append(Dispatcher(factory, settings(webhook_allowed_networks=[])).start())
    enqueue(factory)
    until(lambda: states(factory, hook) == [("failed", 1)])
    with factory() as session, session.begin():
        (d,) = store.deliveries(session, hook)
        assert (d.ok, d.status_code, d.error) == (False, None, "refused: address not allowed")


def test_attempts_stop_at_the_bound(factory, receiver, dispatchers):
    hook = add_hook(factory, receiver.url)
    receiver.codes = [500, 502, 503, 500]
    dispatchers.append(Dispatcher(factory, settings()).start())
    enqueue(factory)
    until(lambda: states(factory, hook) == [("failed", 3)])
    assert attempts(factory, hook) == [(1, 500, False), (2, 502, False), (3, 503, False)]
    assert len(receiver.requests) == 3


def threads_of(dispatcher: Dispatcher) -> int:
    return sum(t.name.startswith(dispatcher.name) for t in threading.enumerate())


@pytest.mark.parametrize("database_url", ["sqlite"], indirect=True)
def test_a_hundred_events_use_a_bounded_number_of_threads(factory, receiver, dispatchers):
    hook = add_hook(factory, receiver.url)
    conf = settings(webhook_workers=3)
    dispatcher = Dispatcher(factory, conf).start()
    dispatchers.append(dispatcher)
    peak = [threads_of(dispatcher)]

    def delivered() -> bool:
        peak.append(threads_of(dispatcher))
        return states(factory, hook).count(("delivered", 1)) == 100

    enqueue(factory, 100)
    until(delivered)
    assert len(receiver.requests) == 100
    assert len({r.headers["X-Event-Id"] for r in receiver.requests}) == 100
    # the pool and the loop, whatever the load (one thread per event before the outbox)
    assert 1 < max(peak) <= conf.webhook_workers + 1
