"""The analysis cache: results keyed by a hash of the effective definition and the request."""

from __future__ import annotations

import hashlib
import json
from typing import Any

from sqlalchemy import Connection, Select, bindparam, delete, func, insert, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import CacheRow, MachineRow, RevisionRow, utcnow

#: Bump when the numerical results of the core change, so cached results are recomputed.
CORE_RESULTS_VERSION = "2"  # 2: exact resonance zones, tracked Campbell modes


def canonical_json(data: Any) -> str:
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)


def content_hash(data: Any) -> str:
    """SHA-256 of the canonical JSON of ``data``."""
    return hashlib.sha256(canonical_json(data).encode()).hexdigest()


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


def _lookup_statement(current: bool) -> Select[int, str, str]:
    number = MachineRow.revision if current else bindparam("number")
    return (
        select(RevisionRow.id, RevisionRow.content_hash, CacheRow.result)
        .join(MachineRow, MachineRow.id == RevisionRow.machine_id)
        .outerjoin(
            CacheRow,
            (CacheRow.definition_hash == RevisionRow.content_hash)
            & (CacheRow.request_hash == bindparam("request_hash")),
        )
        .where(MachineRow.id == bindparam("machine_id"), RevisionRow.number == number)
    )


# built once: constructing the statement per call cost more than running it
_LOOKUP_CURRENT = _lookup_statement(current=True)
_LOOKUP_NUMBER = _lookup_statement(current=False)


def revision_lookup(
    db: Connection, machine_id: int, number: int | None, req_hash: str
) -> tuple[int, str, str | None] | None:
    """(revision row id, content hash, cached result for ``req_hash`` or None) in one Core
    query; None when there is no such machine or revision (machines.get_revision says
    which)."""
    params: dict[str, Any] = {"machine_id": machine_id, "request_hash": req_hash}
    if number is None:
        row = db.execute(_LOOKUP_CURRENT, params).first()
    else:
        row = db.execute(_LOOKUP_NUMBER, params | {"number": number}).first()
    return None if row is None else (int(row[0]), str(row[1]), row[2])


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
    """Keep a result in one short transaction (opened here); a concurrent identical insert
    is no error. A result over CACHE_MAX_ENTRY_BYTES is not kept; beyond CACHE_MAX_ENTRIES
    rows or CACHE_MAX_BYTES of results the oldest are dropped (checked every PRUNE_EVERY
    inserts, so the cache stays under CACHE_MAX_BYTES + PRUNE_EVERY × CACHE_MAX_ENTRY_BYTES)."""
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
    """Drop every cached result (in a transaction opened here); returns how many."""
    with session.begin():
        return int(session.execute(delete(CacheRow)).rowcount or 0)  # type: ignore[attr-defined]
