"""Machines and their revisions: create, read, edit (optimistic concurrency), delete, seed."""

from __future__ import annotations

from typing import Any

from sqlalchemy import Connection, Select, bindparam, func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import CacheRow, MachineRow, RevisionRow, utcnow
from app.db.session import write_transaction
from app.dynamics import preset_dict

from .common import content_hash, validated
from .errors import Conflict, NotFound, PreconditionFailed, PreconditionRequired

SEED_ACTOR = "system (seed)"


def etag(machine: MachineRow) -> str:
    """Strong ETag of a machine's current revision. Ids are never reused (AUTOINCREMENT)
    and revision numbers only grow, so it names one representation for ever."""
    return f'"{machine.id}.{machine.revision}"'


def _check_if_match(if_match: str, machine: MachineRow) -> None:
    """If-Match by the strong comparison (RFC 9110 §13.1.1: an origin server must use it
    for If-Match). A weak tag never matches, so it is a false precondition, 412, like a
    stale one — not 400, since ``W/"…"`` is well-formed — with a message that says so."""
    current = etag(machine)
    tags = [t.strip() for t in if_match.split(",")]
    if any(t == "*" or t == current for t in tags):
        return
    if any(t.startswith("W/") for t in tags):
        raise PreconditionFailed(
            f"If-Match {if_match}: a weak ETag never matches (strong comparison, RFC 9110 "
            f"§13.1.1); send the strong ETag {current} of GET /api/machines/{machine.id}",
            "If-Match",
        )
    raise PreconditionFailed(
        f"stale: If-Match {if_match} but the machine is at {current} "
        f"(revision {machine.revision}); fetch it again and reapply the edit",
        "If-Match",
    )


def list_machines(session: Session) -> list[MachineRow]:
    with session.begin():
        return list(session.scalars(select(MachineRow).order_by(MachineRow.id)))


def get_machine(session: Session, machine_id: int, for_update: bool = False) -> MachineRow:
    """The machine row (locked until the transaction ends if ``for_update``, PostgreSQL)."""
    machine = session.get(MachineRow, machine_id, with_for_update=for_update)
    if machine is None:
        raise NotFound(f"machine {machine_id} not found", "id")
    return machine


def machine_and_revision(
    session: Session, machine_id: int, number: int | None
) -> tuple[MachineRow, RevisionRow]:
    """A machine with its revision ``number`` (current one if None), in one query, so
    both come from one snapshot of the data; NotFound for either."""
    wanted = MachineRow.revision if number is None else number
    row = session.execute(
        select(MachineRow, RevisionRow)
        .outerjoin(
            RevisionRow,
            (RevisionRow.machine_id == MachineRow.id) & (RevisionRow.number == wanted),
        )
        .where(MachineRow.id == machine_id)
    ).first()
    if row is None:
        raise NotFound(f"machine {machine_id} not found", "id")
    machine, rev = row
    if rev is None:
        raise NotFound(
            f"machine {machine_id} has no revision {number or machine.revision} "
            f"(latest is {machine.revision})",
            "revision",
        )
    return machine, rev


def get_revision(session: Session, machine_id: int, number: int | None) -> RevisionRow:
    """Revision ``number`` of a machine (its current one if None); NotFound otherwise."""
    return machine_and_revision(session, machine_id, number)[1]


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
    query; None when there is no such machine or revision (get_revision says which)."""
    params: dict[str, Any] = {"machine_id": machine_id, "request_hash": req_hash}
    if number is None:
        row = db.execute(_LOOKUP_CURRENT, params).first()
    else:
        row = db.execute(_LOOKUP_NUMBER, params | {"number": number}).first()
    return None if row is None else (int(row[0]), str(row[1]), row[2])


_DEFINITION = select(RevisionRow.definition).where(RevisionRow.id == bindparam("revision_id"))


def definition_of(session: Session, revision_id: int) -> dict[str, Any]:
    definition: dict[str, Any] = session.execute(
        _DEFINITION, {"revision_id": revision_id}
    ).scalar_one()
    return definition


def machine_with_definition(session: Session, machine_id: int) -> tuple[MachineRow, RevisionRow]:
    """The machine and its current revision from one snapshot: the ETag of one is the
    version of the other."""
    with session.begin():
        return machine_and_revision(session, machine_id, None)


def list_revisions(session: Session, machine_id: int) -> list[RevisionRow]:
    """Every revision, oldest first, in one query (a machine always has revision 1)."""
    with session.begin():
        revisions = list(
            session.scalars(
                select(RevisionRow)
                .where(RevisionRow.machine_id == machine_id)
                .order_by(RevisionRow.number)
            )
        )
    if not revisions:
        raise NotFound(f"machine {machine_id} not found", "id")
    return revisions


def read_revision(session: Session, machine_id: int, number: int) -> RevisionRow:
    with session.begin():
        return get_revision(session, machine_id, number)


def _check_name_free(session: Session, name: str, machine_id: int | None = None) -> None:
    other = session.scalar(select(MachineRow).where(MachineRow.name == name))
    if other is not None and other.id != machine_id:
        raise Conflict(f"a machine named {name!r} already exists (id {other.id})", "name")


def _normalised(
    definition: dict[str, Any], settings: Settings | None
) -> tuple[dict[str, Any], str]:
    canonical = validated(definition, settings).to_dict()
    return canonical, content_hash(canonical)


def create_machine(
    session: Session,
    definition: dict[str, Any],
    settings: Settings | None,
    created_by: str,
    comment: str = "",
) -> tuple[MachineRow, RevisionRow]:
    """A new machine at revision 1, made by ``created_by`` (an audit label) with
    ``comment``; Conflict if its name is taken (settings None: no limits, for presets)."""
    canonical, digest = _normalised(definition, settings)
    try:
        with write_transaction(session):
            _check_name_free(session, canonical["name"])
            now = utcnow()
            machine = MachineRow(name=canonical["name"], revision=1, created_at=now, updated_at=now)
            rev = RevisionRow(
                number=1,
                definition=canonical,
                content_hash=digest,
                created_at=now,
                created_by=created_by,
                comment=comment,
            )
            machine.revisions.append(rev)
            session.add(machine)
    except IntegrityError:  # a concurrent create took the name between check and insert
        raise Conflict(f"a machine named {canonical['name']!r} already exists", "name") from None
    return machine, rev


def update_machine(
    session: Session,
    machine_id: int,
    definition: dict[str, Any],
    if_match: str | None,
    settings: Settings,
    created_by: str,
    comment: str = "",
) -> tuple[MachineRow, RevisionRow]:
    """Revision n + 1 with ``comment`` (none if the definition is unchanged). ``if_match``
    must carry the current ETag: without it PreconditionRequired, stale PreconditionFailed."""
    try:
        with write_transaction(session):
            machine = get_machine(session, machine_id, for_update=True)
            if if_match is None:
                raise PreconditionRequired(
                    f"send If-Match: {etag(machine)} (the ETag of GET /api/machines/{machine_id})",
                    "If-Match",
                )
            _check_if_match(if_match, machine)
            canonical, digest = _normalised(definition, settings)
            latest = get_revision(session, machine_id, None)
            if digest == latest.content_hash:
                return machine, latest
            _check_name_free(session, canonical["name"], machine_id)
            now = utcnow()
            rev = RevisionRow(
                number=machine.revision + 1,
                definition=canonical,
                content_hash=digest,
                created_at=now,
                created_by=created_by,
                comment=comment,
            )
            machine.revisions.append(rev)
            machine.revision = rev.number
            machine.name = canonical["name"]
            machine.updated_at = now
    except IntegrityError:  # a concurrent edit won the race for revision n + 1 or the name
        raise PreconditionFailed(
            "the machine changed while this edit was saved; fetch it again", "If-Match"
        ) from None
    return machine, rev


def delete_machine(session: Session, machine_id: int) -> None:
    with write_transaction(session):
        session.delete(get_machine(session, machine_id, for_update=True))


def seed_presets(session: Session) -> bool:
    """On an empty database, store the FD-3 preset as machine 'FD-3' (whatever the limits:
    the preset is trusted); True when it did. Start-up runs it inside the migration's
    transaction, under the start-up lock, so concurrent workers seed it once."""
    with session.begin():
        count = session.scalar(select(func.count()).select_from(MachineRow))
    if count == 0:
        create_machine(session, preset_dict("fd3"), None, SEED_ACTOR)
        return True
    return False
