"""API keys, browser sessions and one-time sign-in tokens (their queries: app/store/auth.py).

A key is 256 random bits (``secrets.token_urlsafe(32)``). Only its SHA-256 is stored: with
that much entropy a fast hash cannot be inverted by search, so a slow password hash
(bcrypt, argon2) would add nothing but latency, and an unsalted digest lets one indexed
lookup find the key. The same holds for session cookies and sign-in tokens.
"""

from __future__ import annotations

import hashlib
import secrets
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Literal, get_args

from sqlalchemy import Connection
from sqlalchemy.orm import Session

from app.db.models import ApiKeyRow, BrowserSessionRow, SignInTokenRow, utcnow
from app.db.session import postgresql_lock, reading, write_transaction
from app.errors import Conflict
from app.store import auth as store

Role = Literal["viewer", "engineer", "admin"]
ROLES: tuple[Role, ...] = get_args(Role)
RANK: dict[str, int] = {r: i for i, r in enumerate(ROLES)}
KEY_PREFIX = "mvk_"
LOCAL_NAME = "local user"


def digest(secret: str) -> str:
    """SHA-256 hex of a key, session or sign-in token."""
    return hashlib.sha256(secret.encode()).hexdigest()


def new_secret() -> str:
    return KEY_PREFIX + secrets.token_urlsafe(32)


@dataclass(frozen=True)
class Principal:
    """Who makes a request: a key, directly (``via`` 'key') or through a browser session."""

    key_id: int
    name: str
    role: str
    via: Literal["key", "session"]
    last_used_at: datetime | None = None
    csrf_token: str | None = None  # a session's; None for a key

    @property
    def actor(self) -> str:
        """The audit label: ``NAME (key N)``, ``NAME (key N, browser)`` for a session."""
        return f"{self.name} (key {self.key_id}{', browser' if self.via == 'session' else ''})"

    def allows(self, role: str) -> bool:
        return RANK[self.role] >= RANK[role]


def create_key(
    session: Session, name: str, role: Role, created_by: str | None, local: bool = False
) -> tuple[ApiKeyRow, str]:
    """A new key: its row and the secret, which is shown once and never stored."""
    secret = new_secret()
    row = ApiKeyRow(
        name=name,
        role=role,
        key_hash=digest(secret),
        prefix=secret[: len(KEY_PREFIX) + 6],
        local=local,
        created_at=utcnow(),
        created_by=created_by,
    )
    with session.begin():
        store.add(session, row)
    return row, secret


def list_keys(session: Session) -> list[ApiKeyRow]:
    with session.begin():
        return store.list_keys(session)


#: pg_advisory_xact_lock key of a key's revocation (any fixed 64-bit number; "revoke!!")
PG_REVOKE_LOCK = 0x7265766F6B652121
LAST_ADMIN = "this is the last admin key: create another admin key before revoking it"


def revoke_key(
    session: Session,
    key_id: int,
    caller: int | None = None,
    confirm: bool = False,
    last_admin: bool = False,
) -> ApiKeyRow:
    """Revoke a key (idempotent) and end its browser sessions and sign-in tokens.

    Refused (Conflict) when the key is the last active admin key (the local one does not
    count: nobody knows its secret once its links are used) unless ``last_admin`` (the
    command line's ``--last-admin``), and when it is the caller's own key (``caller``)
    without ``confirm``. The check and the revocation are one transaction, serialised
    (BEGIN IMMEDIATE on SQLite, an advisory lock on PostgreSQL): two admins revoking each
    other at once cannot leave none."""
    with write_transaction(session):
        postgresql_lock(session.connection(), PG_REVOKE_LOCK)
        row = store.get_key(session, key_id)
        if row.revoked_at is None:
            if caller == key_id and not confirm:
                raise Conflict(
                    f"key {key_id} is your own key: revoking it signs you out; send "
                    "confirm=true to revoke it",
                    "confirm",
                )
            if (
                row.role == "admin"
                and not last_admin
                and not store.other_active_admins(session, key_id)
            ):
                raise Conflict(LAST_ADMIN, "key_id")
            row.revoked_at = utcnow()
        store.end_sessions_of(session, key_id)
    return row


def principal_for_key(db: Connection, secret: str) -> Principal | None:
    """The principal of an active key, or None (unknown or revoked): one Core read."""
    row = store.active_key(db, digest(secret))
    if row is None:
        return None
    return Principal(int(row[0]), str(row[1]), str(row[2]), "key", row[3])


def principal_for_session(db: Connection, token: str) -> Principal | None:
    """The principal of a live browser session (its key active), or None: one Core read."""
    row = store.live_session(db, digest(token), utcnow())
    if row is None:
        return None
    return Principal(int(row[0]), str(row[1]), str(row[2]), "session", row[3], str(row[4]))


def needs_touch(principal: Principal, resolution_s: float) -> bool:
    """Whether last_used_at is older than ``resolution_s`` (so a read costs no write)."""
    last = principal.last_used_at
    return last is None or (utcnow() - last).total_seconds() >= resolution_s


def touch(session: Session, key_id: int, resolution_s: float) -> None:
    """Record a use of the key, unless another request did within ``resolution_s``."""
    now = utcnow()
    with session.begin():
        store.touch(session, key_id, now, resolution_s)


def start_session(session: Session, key_id: int, max_age_s: int) -> tuple[str, str]:
    """A new browser session for the key: (cookie token, CSRF token). Expired sessions
    are swept on the way."""
    token, csrf = secrets.token_urlsafe(32), secrets.token_urlsafe(32)
    now = utcnow()
    with session.begin():
        store.sweep_sessions(session, now)
        store.add(
            session,
            BrowserSessionRow(
                token_hash=digest(token),
                key_id=key_id,
                csrf_token=csrf,
                created_at=now,
                expires_at=now + timedelta(seconds=max_age_s),
            ),
        )
    return token, csrf


def end_session(session: Session, token: str) -> None:
    with session.begin():
        store.end_session(session, digest(token))


def holder(session: Session, secret: str) -> tuple[str, str] | None:
    """(name, role) of whom an active key, or an unused one-time sign-in token, signs in
    as; None if it is neither. Nothing is claimed or written: the sign-in page's GET."""
    with reading(session) as db:
        principal = principal_for_key(db, secret)
    if principal is not None:
        return principal.name, principal.role
    with session.begin():
        row = store.sign_in_token_key(session, digest(secret))
        return (row.name, row.role) if row is not None else None


def sign_in(session: Session, secret: str, max_age_s: int) -> tuple[str, str] | None:
    """Exchange an active key, or a one-time sign-in token (consumed here), for a browser
    session; None if it is neither."""
    with reading(session) as db:
        principal = principal_for_key(db, secret)
    if principal is not None:
        return start_session(session, principal.key_id, max_age_s)
    with session.begin():
        key_id = store.claim_sign_in_token(session, digest(secret))
    if key_id is None:
        return None
    return start_session(session, key_id, max_age_s)


#: pg_advisory_xact_lock key of the first-start sign-in (any fixed 64-bit number; "signin!!")
PG_SIGNIN_LOCK = 0x7369676E696E2121


def first_start_token(
    session: Session, window_s: float = 60.0, now: datetime | None = None
) -> str | None:
    """While no key but the local one exists (none was ever created by an admin), a fresh
    one-time sign-in token for the local user (an admin key whose secret is discarded).
    None once real keys exist, or once the local user was revoked (it stays revoked: there
    is only ever one local key, see migration 0010).

    A *start* is every process that calls this within ``window_s`` seconds of the first
    one (``uvicorn --workers N``, replicas started together): each gets its own token and
    every one of them works. The first call of a start voids every unused token of earlier
    starts, so a link printed at an earlier start is dead. All the tokens of one start
    carry its start time as ``created_at``, so the window is anchored at the start's
    first call (later calls cannot stretch it) and signing in with some of them does not
    move it. Each token works once (``sign_in`` deletes it). ``now`` (UTC): tests only.

    The whole read-then-write runs serialised across processes: ``BEGIN IMMEDIATE`` on
    SQLite, a transaction-scoped advisory lock on PostgreSQL. So two first starts cannot
    both create the local key (the unique index ``uq_api_keys_local`` would refuse the
    second anyway), and a start's voiding cannot delete a token that a process of the
    same start has just printed."""
    now = now or utcnow()
    with write_transaction(session):
        postgresql_lock(session.connection(), PG_SIGNIN_LOCK)
        if store.other_key_exists(session):
            return None
        local = store.local_key(session)
        if local is None:
            local = ApiKeyRow(
                name=LOCAL_NAME,
                role="admin",
                key_hash=digest(new_secret()),  # nobody learns this secret
                prefix="(local)",
                local=True,
                created_at=now,
                created_by="first start",
            )
            store.add(session, local)
            session.flush()
        elif local.revoked_at is not None:
            return None
        start = store.first_token_time(session, local.id)
        if start is None or abs((now - start).total_seconds()) >= window_s:
            # a new start: the links of earlier starts are void
            store.void_sign_in_tokens(session, local.id)
            start = now
        token = secrets.token_urlsafe(32)
        store.add(
            session, SignInTokenRow(token_hash=digest(token), key_id=local.id, created_at=start)
        )
    return token
