"""The fleet: every machine's status, last measurement, worst zone and worn elements; and
the one step that refreshes a machine's status and notifies the webhooks of a change."""

from __future__ import annotations

from collections.abc import Callable
from datetime import datetime
from typing import Any

from sqlalchemy import or_, select
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import MachineRow, MachineStatusRow, RunningRow, SnapshotRow
from app.dynamics.identify import confident_groups

from . import alarms, running, webhooks


def update_status(
    session: Session, settings: Settings, factory: Callable[[], Session], machine_id: int
) -> MachineStatusRow:
    """Re-evaluate the machine's status; a change is queued to the webhooks."""
    row, change = alarms.refresh(session, settings, machine_id)
    if change is not None:
        webhooks.notify(factory, settings, change)
    return row


#: "worn": an identifiable group whose whole 95 % interval lies below this stiffness
#: factor, i.e. more than 5 % softer than new with confidence (a 1 % change found with
#: confidence is real but no wear to report)
WORN_BELOW = 0.95


def worn_elements(report: dict[str, Any] | None) -> list[str]:
    """Groups an identification finds worn (see WORN_BELOW): 'isolator 70 %'."""
    return [
        f"{g['group']} {100 * g['stiffness_factor']:.0f} %"
        for g in confident_groups(report)
        if g["stiffness_interval"][1] < WORN_BELOW
    ]


def _last_measurement(session: Session, machine_id: int) -> datetime | None:
    has_running = select(RunningRow.id).where(RunningRow.snapshot_id == SnapshotRow.id).exists()
    return session.scalars(
        select(SnapshotRow.taken_at)
        .where(SnapshotRow.machine_id == machine_id)
        .where(
            or_(
                SnapshotRow.measured.is_not(None),
                SnapshotRow.identification.is_not(None),
                has_running,
            )
        )
        .order_by(SnapshotRow.taken_at.desc())
    ).first()


def fleet(
    session: Session, settings: Settings, factory: Callable[[], Session]
) -> list[dict[str, Any]]:
    """One row per machine (FleetRow), by name; each status is re-evaluated."""
    with session.begin():
        machines = [(m.id, m.name) for m in session.scalars(select(MachineRow))]
    rows = []
    for machine_id, name in sorted(machines, key=lambda m: m[1].casefold()):
        status = update_status(session, settings, factory, machine_id)
        with session.begin():
            last_run = running.latest(session, machine_id)
            ident = alarms.latest_snapshot(session, machine_id, identified=True)
            report = ident.identification if ident is not None else None
            last = _last_measurement(session, machine_id)
        result = last_run[0].result if last_run is not None else None
        worst_v = (
            max(c["velocity_rms_mm_s"] for c in result["channels"]) if result is not None else None
        )
        rows.append(
            {
                "id": machine_id,
                "name": name,
                "status": status.status,
                "reasons": status.reasons,
                "last_measurement_at": last,
                "worst_zone": result["worst_zone"] if result is not None else None,
                "worst_velocity_rms_mm_s": worst_v,
                "worn_elements": worn_elements(report),
            }
        )
    return rows
