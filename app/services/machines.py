"""Machines and their revisions: create, read, edit (optimistic concurrency), delete, seed."""

from __future__ import annotations

from typing import Any

from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import MachineRow, RevisionRow, utcnow
from app.db.session import write_transaction
from app.dynamics import preset_dict
from app.errors import Conflict, NotFound, PreconditionFailed, PreconditionRequired
from app.store import machines
from app.store.cache import content_hash
from app.store.machines import get_machine, get_revision, machine_and_revision, validated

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
        return machines.list_machines(session)


def machine_with_definition(session: Session, machine_id: int) -> tuple[MachineRow, RevisionRow]:
    """The machine and its current revision from one snapshot: the ETag of one is the
    version of the other."""
    with session.begin():
        return machine_and_revision(session, machine_id, None)


def list_revisions(session: Session, machine_id: int) -> list[RevisionRow]:
    """Every revision, oldest first, in one query (a machine always has revision 1)."""
    with session.begin():
        revisions = machines.list_revisions(session, machine_id)
    if not revisions:
        raise NotFound(f"machine {machine_id} not found", "id")
    return revisions


def read_revision(session: Session, machine_id: int, number: int) -> RevisionRow:
    with session.begin():
        return get_revision(session, machine_id, number)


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
            machines.check_name_free(session, canonical["name"])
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
            machines.add_machine(session, machine)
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
            machines.check_name_free(session, canonical["name"], machine_id)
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
        machines.delete_machine(session, machine_id)


def seed_presets(session: Session) -> bool:
    """On an empty database, store the FD-3 preset as machine 'FD-3' (whatever the limits:
    the preset is trusted); True when it did. Start-up runs it inside the migration's
    transaction, under the start-up lock, so concurrent workers seed it once."""
    with session.begin():
        count = machines.count_machines(session)
    if count == 0:
        create_machine(session, preset_dict("fd3"), None, SEED_ACTOR)
        return True
    return False
