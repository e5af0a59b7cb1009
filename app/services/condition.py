"""Technical state: snapshot comparison (MAC pairing), trends, measured data, identification."""

from __future__ import annotations

import json
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import SnapshotRow
from app.dynamics import Machine, ModelError, apply_condition, assemble
from app.dynamics.identify import (
    Measured,
    compare_modal,
    confident,
    confident_groups,
    default_groups,
)
from app.dynamics.trend import Trend, TrendBaseline, TrendSnapshot, baseline_modes, tracked_modes
from app.errors import Conflict
from app.schemas import IdentifyRequest, SnapshotCreate
from app.store import snapshots
from app.store.machines import get_revision, machine_of
from app.store.snapshots import insert_snapshot

from . import limits, workers
from .analysis import exact_modal as _modal
from .analysis import modal_text


def _snapshot_of(session: Session, machine_id: int, snapshot_id: int, path: str) -> SnapshotRow:
    with session.begin():
        snap = snapshots.get_snapshot(session, snapshot_id, path)
    if snap.machine_id != machine_id:
        raise ModelError.single(path, f"snapshot {snapshot_id} belongs to another machine")
    return snap


def _baseline_of(session: Session, snap: SnapshotRow, settings: Settings) -> Machine:
    return machine_of(session, snap, settings)


def compare(
    session: Session, settings: Settings, machine_id: int, a: int, b: int | None
) -> dict[str, Any]:
    """Snapshot ``a`` against ``b`` (None: against a's baseline revision), modes by MAC."""
    sa = _snapshot_of(session, machine_id, a, "a")
    base = _baseline_of(session, sa, settings)
    limits.check_budget("compare", base.to_dict(), {"snapshots": 1}, settings)
    if b is None:
        other: dict[str, Any] = {
            "kind": "baseline",
            "revision": sa.revision.number,
            "label": f"revision {sa.revision.number} baseline",
        }
        results_a, results_b = _modal(session, settings, base), sa.results
        first = other
        second = {"kind": "snapshot", "id": sa.id, "label": sa.label}
    else:
        sb = _snapshot_of(session, machine_id, b, "b")
        if [x.name for x in _baseline_of(session, sb, settings).bodies] != [
            x.name for x in base.bodies
        ]:
            raise ModelError.single("b", "the two snapshots' revisions have different bodies")
        results_a, results_b = sa.results, sb.results
        first = {"kind": "snapshot", "id": sa.id, "label": sa.label}
        second = {"kind": "snapshot", "id": sb.id, "label": sb.label}
    M = assemble(base, sparse=False).M
    return {"a": first, "b": second, **compare_modal(results_a, results_b, M).to_dict()}


def trend(session: Session, settings: Settings, machine_id: int) -> dict[str, Any]:
    """Each snapshot's modes tracked by MAC against its baseline revision, by taken_at."""
    with session.begin():
        snaps = snapshots.list_snapshots(session, machine_id)
        current = get_revision(session, machine_id, None)
    base = machine_of(session, current, settings)
    limits.check_budget("trend", current.definition, {"snapshots": len(snaps)}, settings)
    baseline = _modal(session, settings, base)
    M = assemble(base, sparse=False).M
    rows = []
    for s in snaps:
        other = s.revision.number != current.number
        rows.append(
            TrendSnapshot(
                id=s.id,
                label=s.label,
                taken_at=s.taken_at.isoformat(),
                revision=s.revision.number,
                modes=[] if other else tracked_modes(compare_modal(baseline, s.results, M)),
                note="another revision: compare it against its own baseline" if other else None,
            )
        )
    return Trend(TrendBaseline(current.number, baseline_modes(baseline, M)), rows).to_dict()


def set_measured(
    session: Session,
    settings: Settings,
    snapshot_id: int,
    measured: dict[str, Any],
    measured_by: str,
    measured_at: datetime | None = None,
    overwrite: bool = False,
) -> SnapshotRow:
    """Validate measured data against the snapshot's machine and store it with the snapshot,
    signed by ``measured_by`` (an audit label), dated ``measured_at`` (default: the
    snapshot's taken_at). Data already stored are replaced only with ``overwrite``
    (Conflict otherwise: nothing is lost silently)."""
    with session.begin():
        snap = snapshots.get_snapshot(session, snapshot_id)
    Measured.from_dict(measured, _baseline_of(session, snap, settings))
    with session.begin():
        row = snapshots.get_snapshot(session, snapshot_id)
        if row.measured is not None and not overwrite:
            when = row.measured_when
            raise Conflict(
                f"snapshot {snapshot_id} already has measured data"
                + (f" (by {row.measured_by})" if row.measured_by else "")
                + (f", taken {when:%Y-%m-%d}" if when else "")
                + ": send overwrite=true to replace them",
                "overwrite",
            )
        row.measured = measured
        row.measured_by = measured_by
        if measured_at is not None and measured_at.tzinfo is None:
            measured_at = measured_at.replace(tzinfo=UTC)
        row.measured_at = measured_at or row.taken_at
        _ = row.revision.number
    return row


@dataclass(frozen=True)
class IdentificationInput:
    """What an identification request resolves to, its input checked: the snapshot (if
    any), the revision, the machine, the measured data and the element groups."""

    snap: SnapshotRow | None
    revision_id: int
    revision_number: int
    machine: Machine
    raw: dict[str, Any]
    groups: dict[str, list[str]]

    def cost(self) -> float:
        """The identification's cost (the limits policy's model: groups × starts × DOF³)."""
        size = limits.Size.of(self.machine.to_dict())
        return limits.cost("identify", size, {"groups": self.groups}).value


def identification_input(
    session: Session, settings: Settings, machine_id: int, req: IdentifyRequest
) -> IdentificationInput:
    """Resolve and check ``req`` (ModelError/NotFound before any work)."""
    snap = None
    if req.snapshot is not None:
        snap = _snapshot_of(session, machine_id, req.snapshot, "snapshot")
        if not snap.measured:
            raise ModelError.single("snapshot", f"snapshot {snap.id} has no measured data")
        number: int | None = snap.revision.number
        raw = snap.measured
    else:
        if req.measured is None:
            raise ModelError.single("measured", "required (or a snapshot with measured data)")
        number = req.revision
        raw = req.measured
    with session.begin():
        revision = get_revision(session, machine_id, number)
    revision_id, revision_number = revision.id, revision.number
    machine = machine_of(session, revision, settings)
    Measured.from_dict(raw, machine)  # the input's errors before any work
    groups = req.groups
    if groups is None:
        groups = (
            {e.name: [e.name] for e in machine.elements}
            if req.per_element
            else default_groups(machine)
        )
    return IdentificationInput(snap, revision_id, revision_number, machine, raw, groups)


def run_identification(
    session: Session, settings: Settings, machine_id: int, req: IdentifyRequest, actor: str
) -> dict[str, Any]:
    """Identify element factors from ``req.measured`` or a stored snapshot's measured data
    (the report is stored with that snapshot); ``save_as`` stores the identified condition
    as a new snapshot (flagged when it is not a confident answer). ``actor`` signs the
    stored report and snapshot (``identified_by``). One unit of work: everything is computed
    first, then written in one transaction, so a failure at any step stores nothing."""
    given = identification_input(session, settings, machine_id, req)
    snap, machine, raw = given.snap, given.machine, given.raw
    revision_id, revision_number = given.revision_id, given.revision_number
    params = {"measured": raw, "groups": given.groups, "damping": req.damping}
    report: dict[str, Any] = json.loads(
        workers.execute("identify", machine.to_dict(), params, settings)
    )
    report["revision"] = revision_number
    report["identified_by"] = actor
    if snap is not None:
        report["snapshot"] = snap.id
    saved = None
    if req.save_as:
        flags = doubts(report)
        # the identified state held when the data were measured, not when identified
        measured_when = snap.measured_when if snap is not None else None
        new = SnapshotCreate(
            label=req.save_as,
            taken_at=measured_when,
            measured_at=measured_when,
            revision=revision_number,
            condition=_confident_condition(report),
            notes="identified state"
            + (f" — NOT A CONFIDENT ANSWER: {'; '.join(flags)}" if flags else ""),
            measured=raw,
        )
        condition = new.condition_dict()
        effective = apply_condition(machine, condition)  # validated before it is stored
        results = json.loads(modal_text(effective.to_dict(), "exact", None, settings))
        saved = (new, condition, results)
        report["saved_flagged"] = bool(flags)
    with session.begin():
        if saved is not None:
            new, condition, results = saved
            created = insert_snapshot(
                session, machine_id, revision_id, new, condition, new.measured, results, actor
            )
            report["saved_snapshot"] = created.id
            # the saved state carries the report, verdicts and flags
            created.identification = report
            created.identified_by = actor
        if snap is not None:
            row = snapshots.get_snapshot(session, snap.id, "snapshot")
            row.identification = report
            row.identified_by = actor
    return report


def _confident_condition(report: dict[str, Any]) -> dict[str, dict[str, float]]:
    """The identified condition of the groups that are a confident answer (an accepted
    fit, identifiable: :func:`confident_groups`); every other element keeps its design
    values, and a damping factor is kept only where it is confident too."""
    ok = bool(report["goodness_of_fit"]["acceptable"])
    out: dict[str, dict[str, float]] = {}
    for g in confident_groups(report):
        for name in g["elements"]:
            factors = dict(report["condition"][name])
            if not confident(ok, g.get("damping_status")):
                factors.pop("damping", None)
            out[name] = factors
    return out


def doubts(report: dict[str, Any]) -> list[str]:
    """Why an identified state is not a confident answer (empty: it is)."""
    out = [f"{p} at the search bound" for p in report["at_bound"]]
    out += [f"{p} not determined by these data" for p in report["not_determined"]]
    out += [f"not identifiable: {' ~ '.join(c)}" for c in report["confounded"]]
    if not report["goodness_of_fit"]["acceptable"]:
        out.append("the model does not fit the data within the stated errors")
    if report["identifiable"] is False and not out:
        out.append("not identifiable from these data")
    sure = {g["group"] for g in confident_groups(report)}
    left = [g["group"] for g in report["groups"] if g["group"] not in sure]
    if left:
        out.append(f"kept at the design values (no confident answer): {', '.join(left)}")
    return out
