"""Machines and their revisions: the rows, and the one loader of a revision's validated
core :class:`~app.dynamics.Machine` (of a revision, or of a snapshot's revision)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from sqlalchemy import bindparam, func, select
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import MachineRow, RevisionRow, SnapshotRow
from app.dynamics import Machine, ModelError, apply_condition
from app.errors import Conflict, LimitExceeded, NotFound

from .rows import get_or_404

# ---------------------------------------------------------------------------- validation


def check_size(definition: dict[str, Any], settings: Settings, prefix: str = "") -> None:
    """Bodies and elements per machine within the configured limits."""
    n_bodies = len(definition.get("bodies") or [])
    n_elements = len(definition.get("elements") or [])
    if n_bodies > settings.max_bodies:
        raise LimitExceeded(
            f"{n_bodies} bodies exceed the limit of {settings.max_bodies} (MAX_BODIES)",
            f"{prefix}bodies",
        )
    if n_elements > settings.max_elements:
        raise LimitExceeded(
            f"{n_elements} elements exceed the limit of {settings.max_elements} (MAX_ELEMENTS)",
            f"{prefix}elements",
        )


def validated(definition: dict[str, Any], settings: Settings | None, prefix: str = "") -> Machine:
    """A core Machine from a definition, within the limits of ``settings`` (None: trusted
    data such as a preset, no limits); ModelError paths get ``prefix``."""
    if settings is not None:
        check_size(definition, settings, prefix)
    try:
        return Machine.from_dict(definition)
    except ModelError as err:
        raise err.prefixed(prefix) from None


_DEFINITION = select(RevisionRow.definition).where(RevisionRow.id == bindparam("revision_id"))


def definition_of(session: Session, revision_id: int) -> dict[str, Any]:
    """The stored definition of a revision row; NotFound when it is gone."""
    definition: dict[str, Any] | None = session.execute(
        _DEFINITION, {"revision_id": revision_id}
    ).scalar_one_or_none()
    if definition is None:
        raise NotFound(f"revision {revision_id} not found", "revision")
    return definition


def machine_of(
    session: Session,
    source: RevisionRow | SnapshotRow,
    settings: Settings | None,
    condition: Mapping[str, Any] | None = None,
) -> Machine:
    """The validated core Machine of a revision, or of a snapshot's revision, with the
    element factors of ``condition`` applied when given (e.g. a snapshot's own
    ``condition``). Limits of ``settings`` apply (None: none). The definition is read in the
    caller's transaction, or in one of its own (a row expired by a commit is reloaded);
    NotFound when a snapshot's machine went meanwhile; ModelError (the field and the rule)
    when the stored definition is not a valid machine."""
    if session.in_transaction():
        definition = _definition(session, source)
    else:
        with session.begin():
            definition = _definition(session, source)
    machine = validated(definition, settings)
    return machine if condition is None else apply_condition(machine, dict(condition))


def _definition(session: Session, source: RevisionRow | SnapshotRow) -> dict[str, Any]:
    if isinstance(source, RevisionRow):
        return source.definition
    return _snapshot_definition(session, source)


def _snapshot_definition(session: Session, snap: SnapshotRow) -> dict[str, Any]:
    try:
        return definition_of(session, snap.revision_id)
    except NotFound:
        raise NotFound(f"machine {snap.machine_id} not found", "id") from None


# ---------------------------------------------------------------------------- machines


def list_machines(session: Session) -> list[MachineRow]:
    return list(session.scalars(select(MachineRow).order_by(MachineRow.id)))


def machine_ids(session: Session) -> list[int]:
    return list(session.scalars(select(MachineRow.id).order_by(MachineRow.id)))


def count_machines(session: Session) -> int:
    return int(session.scalar(select(func.count()).select_from(MachineRow)) or 0)


def machine_named(session: Session, name: str) -> MachineRow | None:
    return session.scalars(select(MachineRow).where(MachineRow.name == name)).first()


def get_machine(session: Session, machine_id: int, for_update: bool = False) -> MachineRow:
    """The machine row (locked until the transaction ends if ``for_update``, PostgreSQL)."""
    return get_or_404(
        session, MachineRow, machine_id, f"machine {machine_id}", for_update=for_update
    )


def check_name_free(session: Session, name: str, machine_id: int | None = None) -> None:
    other = session.scalar(select(MachineRow).where(MachineRow.name == name))
    if other is not None and other.id != machine_id:
        raise Conflict(f"a machine named {name!r} already exists (id {other.id})", "name")


def add_machine(session: Session, machine: MachineRow) -> None:
    session.add(machine)


def delete_machine(session: Session, machine_id: int) -> None:
    session.delete(get_machine(session, machine_id, for_update=True))


# ---------------------------------------------------------------------------- revisions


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


def revision_by_id(session: Session, revision_id: int) -> RevisionRow:
    """The revision row ``revision_id``; NotFound when it is gone."""
    return get_or_404(session, RevisionRow, revision_id, f"revision {revision_id}", "revision")


def revision_exists(session: Session, revision_id: int) -> bool:
    return session.get(RevisionRow, revision_id) is not None


def list_revisions(session: Session, machine_id: int) -> list[RevisionRow]:
    """Every revision, oldest first (empty for an unknown machine)."""
    return list(
        session.scalars(
            select(RevisionRow)
            .where(RevisionRow.machine_id == machine_id)
            .order_by(RevisionRow.number)
        )
    )
