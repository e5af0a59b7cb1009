"""API keys, browser sessions and one-time sign-in tokens (only their SHA-256 digests)."""

from __future__ import annotations

from datetime import datetime, timedelta

from sqlalchemy import Connection, Row, bindparam, delete, func, or_, select, update
from sqlalchemy.orm import Session

from app.db.models import ApiKeyRow, BrowserSessionRow, SignInTokenRow

from .rows import get_or_404


def add(session: Session, row: ApiKeyRow | BrowserSessionRow | SignInTokenRow) -> None:
    session.add(row)


def list_keys(session: Session) -> list[ApiKeyRow]:
    return list(session.scalars(select(ApiKeyRow).order_by(ApiKeyRow.id)))


def get_key(session: Session, key_id: int) -> ApiKeyRow:
    return get_or_404(session, ApiKeyRow, key_id, f"key {key_id}")


def other_active_admins(session: Session, key_id: int) -> int:
    """How many active admin keys other than ``key_id`` and the local one exist."""
    return int(
        session.scalar(
            select(func.count())
            .select_from(ApiKeyRow)
            .where(
                ApiKeyRow.role == "admin",
                ApiKeyRow.revoked_at.is_(None),
                ApiKeyRow.local.is_(False),
                ApiKeyRow.id != key_id,
            )
        )
        or 0
    )


def end_sessions_of(session: Session, key_id: int) -> None:
    """Delete the key's browser sessions and sign-in tokens."""
    session.execute(delete(BrowserSessionRow).where(BrowserSessionRow.key_id == key_id))
    session.execute(delete(SignInTokenRow).where(SignInTokenRow.key_id == key_id))


# built once, with bound parameters: these reads run on every request
_BY_KEY = select(ApiKeyRow.id, ApiKeyRow.name, ApiKeyRow.role, ApiKeyRow.last_used_at).where(
    ApiKeyRow.revoked_at.is_(None), ApiKeyRow.key_hash == bindparam("key_hash")
)


def active_key(db: Connection, key_hash: str) -> Row[int, str, str, datetime | None] | None:
    """(id, name, role, last_used_at) of the active key with this digest: one Core read."""
    return db.execute(_BY_KEY, {"key_hash": key_hash}).first()


_BY_SESSION = (
    select(
        ApiKeyRow.id,
        ApiKeyRow.name,
        ApiKeyRow.role,
        ApiKeyRow.last_used_at,
        BrowserSessionRow.csrf_token,
    )
    .join(ApiKeyRow, ApiKeyRow.id == BrowserSessionRow.key_id)
    .where(
        ApiKeyRow.revoked_at.is_(None),
        BrowserSessionRow.token_hash == bindparam("token_hash"),
        BrowserSessionRow.expires_at > bindparam("now"),
    )
)


def live_session(
    db: Connection, token_hash: str, now: datetime
) -> Row[int, str, str, datetime | None, str] | None:
    """(key id, name, role, last_used_at, csrf token) of a live session whose key is
    active: one Core read."""
    return db.execute(_BY_SESSION, {"token_hash": token_hash, "now": now}).first()


def touch(session: Session, key_id: int, now: datetime, resolution_s: float) -> None:
    """Set the key's last_used_at to ``now`` unless it is within ``resolution_s`` of it."""
    session.execute(
        update(ApiKeyRow)
        .where(
            ApiKeyRow.id == key_id,
            or_(
                ApiKeyRow.last_used_at.is_(None),
                ApiKeyRow.last_used_at <= now - timedelta(seconds=resolution_s),
            ),
        )
        .values(last_used_at=now)
    )


def sweep_sessions(session: Session, now: datetime) -> None:
    """Delete the browser sessions expired at ``now``."""
    session.execute(delete(BrowserSessionRow).where(BrowserSessionRow.expires_at <= now))


def end_session(session: Session, token_hash: str) -> None:
    session.execute(delete(BrowserSessionRow).where(BrowserSessionRow.token_hash == token_hash))


def claim_sign_in_token(session: Session, token_hash: str) -> int | None:
    """Delete the sign-in token with this digest; its key id, or None. The DELETE is the
    claim: of two racing sign-ins only one deletes the row."""
    key_id: int | None = session.execute(
        delete(SignInTokenRow)
        .where(SignInTokenRow.token_hash == token_hash)
        .returning(SignInTokenRow.key_id)
    ).scalar_one_or_none()
    return key_id


def sign_in_token_key(session: Session, token_hash: str) -> ApiKeyRow | None:
    """The active key an unused sign-in token with this digest signs in as (not claimed)."""
    return session.scalar(
        select(ApiKeyRow)
        .join(SignInTokenRow, SignInTokenRow.key_id == ApiKeyRow.id)
        .where(SignInTokenRow.token_hash == token_hash, ApiKeyRow.revoked_at.is_(None))
    )


def other_key_exists(session: Session) -> bool:
    """Whether any key but the local one exists (revoked ones included)."""
    return (
        session.scalar(select(ApiKeyRow.id).where(ApiKeyRow.local.is_(False)).limit(1)) is not None
    )


def local_key(session: Session) -> ApiKeyRow | None:
    return session.scalar(select(ApiKeyRow).where(ApiKeyRow.local.is_(True)))


def first_token_time(session: Session, key_id: int) -> datetime | None:
    """When the key's oldest unused sign-in token was made."""
    return session.scalar(
        select(func.min(SignInTokenRow.created_at)).where(SignInTokenRow.key_id == key_id)
    )


def void_sign_in_tokens(session: Session, key_id: int) -> None:
    session.execute(delete(SignInTokenRow).where(SignInTokenRow.key_id == key_id))
