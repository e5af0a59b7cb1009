"""The webhook outbox's SQL (app/store/webhooks.py) on SQLite and PostgreSQL: due events
longest-waiting first, a claim taken once, the next time due, and the events gone with
their hook."""

from __future__ import annotations

from collections.abc import Iterator
from datetime import timedelta

import pytest
from sqlalchemy.orm import Session

from app.db.models import WebhookEventRow, WebhookRow, utcnow
from app.db.session import make_engine, make_session_factory
from app.store import webhooks as store

NOW = utcnow()


@pytest.fixture
def session(database_url: str) -> Iterator[Session]:
    engine = make_engine(database_url)
    with make_session_factory(engine)() as s:
        yield s
    engine.dispose()


def _hook_with_events(session: Session, due_in_s: list[float]) -> int:
    with session.begin():
        hook = store.add_hook(session, WebhookRow(url="http://10.0.0.1/h", secret="s" * 32))
        for n, due in enumerate(due_in_s):
            store.add_event(
                session,
                WebhookEventRow(
                    webhook_id=hook.id,
                    event_id=f"e{n}",
                    machine_id=1,
                    body="{}",
                    state="pending",
                    attempts=0,
                    next_attempt_at=NOW + timedelta(seconds=due),
                    created_at=NOW,
                ),
            )
    return hook.id


def test_due_events_come_longest_waiting_first_and_skip_those_under_way(session):
    _hook_with_events(session, [-1.0, -5.0, 30.0, -3.0])
    with session.begin():
        due = store.due_events(session, NOW, 10, set())
        assert [e.event_id for e in due] == ["e1", "e3", "e0"]
        assert [e.event_id for e in store.due_events(session, NOW, 2, set())] == ["e1", "e3"]
        left = store.due_events(session, NOW, 10, {due[0].id})
        assert [e.event_id for e in left] == ["e3", "e0"]
        assert store.next_due(session) == NOW - timedelta(seconds=5)
        assert store.pending_count(session) == 4


def test_a_claim_is_taken_once_and_moves_the_event_past_now(session):
    _hook_with_events(session, [-1.0])
    lease = NOW + timedelta(seconds=60)
    with session.begin():
        (event,) = store.due_events(session, NOW, 10, set())
        assert store.claim_event(session, event.id, NOW, lease)
    with session.begin():
        assert not store.claim_event(session, event.id, NOW, lease)  # taken: not due
        assert store.due_events(session, NOW, 10, set()) == []
        assert store.next_due(session) == lease
    later = lease + timedelta(seconds=1)  # the lease ran out: due again
    with session.begin():
        assert store.claim_event(session, event.id, later, later + timedelta(seconds=60))


def test_finished_events_are_not_due_and_events_go_with_their_hook(session):
    hook_id = _hook_with_events(session, [-1.0, -2.0])
    with session.begin():
        first, second = store.events(session, hook_id)
        first.state, second.state = "delivered", "failed"
    with session.begin():
        assert store.due_events(session, NOW, 10, set()) == []
        assert store.next_due(session) is None and store.pending_count(session) == 0
        store.delete_hook(session, hook_id)
    with session.begin():
        assert store.events(session, hook_id) == []
