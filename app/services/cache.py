"""Analysis cache: results keyed by a hash of the effective definition and the request."""

from __future__ import annotations

from typing import Any

from sqlalchemy import delete, func, insert, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import CacheRow, utcnow

from .common import CORE_RESULTS_VERSION, content_hash


def request_hash(kind: str, params: dict[str, Any]) -> str:
    """Hash of what is asked, besides the definition: kind, parameters, core version."""
    return content_hash({"kind": kind, "core": CORE_RESULTS_VERSION, **params})


def lookup(session: Session, definition_hash: str, req_hash: str) -> str | None:
    result: str | None = session.execute(
        select(CacheRow.result).where(
            CacheRow.definition_hash == definition_hash, CacheRow.request_hash == req_hash
        )
    ).scalar_one_or_none()
    return result


_INSERT = insert(CacheRow)

#: The oldest rows beyond the limits are dropped every this many inserts (not on each).
PRUNE_EVERY = 32
_inserts = 0


def store(
    session: Session,
    definition_hash: str,
    req_hash: str,
    kind: str,
    text: str,
    settings: Settings,
) -> None:
    """Keep a result in one short transaction; a concurrent identical insert is no error.
    A result over CACHE_MAX_ENTRY_BYTES is not kept; beyond CACHE_MAX_ENTRIES rows or
    CACHE_MAX_BYTES of results the oldest are dropped (checked every PRUNE_EVERY inserts,
    so the cache stays under CACHE_MAX_BYTES + PRUNE_EVERY × CACHE_MAX_ENTRY_BYTES)."""
    global _inserts
    if settings.cache_max_entries <= 0 or settings.cache_max_bytes <= 0:
        return
    if len(text) > settings.cache_max_entry_bytes:
        return
    try:
        with session.begin():
            session.execute(
                _INSERT,
                {
                    "definition_hash": definition_hash,
                    "request_hash": req_hash,
                    "kind": kind,
                    "result": text,
                    "created_at": utcnow(),
                },
            )
            _inserts += 1
            if _inserts % PRUNE_EVERY == 0:
                session.flush()
                prune(session, settings.cache_max_entries, settings.cache_max_bytes)
    except IntegrityError:
        return


def prune(session: Session, max_entries: int, max_bytes: int | None = None) -> None:
    """Drop the oldest rows beyond ``max_entries`` rows or ``max_bytes`` of result text
    (within the caller's transaction)."""
    cutoff = session.scalar(
        select(CacheRow.created_at)
        .order_by(CacheRow.created_at.desc())
        .offset(max_entries)
        .limit(1)
    )
    if cutoff is not None:
        session.execute(delete(CacheRow).where(CacheRow.created_at <= cutoff))
    if max_bytes is None:
        return
    # newest first, the running total of sizes: the first row past max_bytes and all
    # older ones go (a window function: SQLite ≥ 3.25 and PostgreSQL)
    running = (
        select(
            CacheRow.created_at,
            func.sum(func.length(CacheRow.result))
            .over(order_by=CacheRow.created_at.desc())
            .label("total"),
        )
    ).subquery()
    oldest_kept_past = session.scalar(
        select(func.max(running.c.created_at)).where(running.c.total > max_bytes)
    )
    if oldest_kept_past is not None:
        session.execute(delete(CacheRow).where(CacheRow.created_at <= oldest_kept_past))


def clear(session: Session) -> int:
    """Drop every cached result; returns how many."""
    with session.begin():
        return int(session.execute(delete(CacheRow)).rowcount or 0)  # type: ignore[attr-defined]
