"""Revisions compared: the fields changed, in words, and the modal shift (MAC-paired)."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from app.config import Settings
from app.dynamics import assemble
from app.dynamics.diff import definition_changes
from app.dynamics.identify import compare_modal
from app.store.machines import get_revision, machine_of

from .analysis import exact_modal


def diff(session: Session, settings: Settings, machine_id: int, a: int, b: int) -> dict[str, Any]:
    """Revision ``a`` → ``b`` of a machine: ``changes`` (path, kind, old, new, text) and
    ``modal_shift`` (the snapshot comparison's MAC-paired table; None with
    ``modal_shift_note`` when the two have different bodies, so no common DOFs)."""
    with session.begin():
        ra = get_revision(session, machine_id, a)
        rb = get_revision(session, machine_id, b)
        old, new = ra.definition, rb.definition
        meta = {
            "a": {"revision": ra.number, "comment": ra.comment, "created_at": ra.created_at},
            "b": {"revision": rb.number, "comment": rb.comment, "created_at": rb.created_at},
        }
    changes = [c.to_dict() for c in definition_changes(old, new)]
    ma, mb = machine_of(session, ra, settings), machine_of(session, rb, settings)
    shift: dict[str, Any] | None = None
    note = ""
    if ma.dof_labels != mb.dof_labels:
        note = "the revisions have different bodies: no common DOFs to pair modes by MAC"
    else:
        M = assemble(ma, sparse=False).M
        shift = compare_modal(
            exact_modal(session, settings, ma), exact_modal(session, settings, mb), M
        ).to_dict()
    return {**meta, "changes": changes, "modal_shift": shift, "modal_shift_note": note}
