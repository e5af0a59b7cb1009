"""The fleet: every machine's status, last measurement, worst zone and worn elements."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from app.dynamics.identify import confident_groups
from app.store.alarms import statuses
from app.store.machines import list_machines
from app.store.measurements import last_measurement, latest_running
from app.store.snapshots import latest_snapshot

from .status import unjudged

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


def fleet(session: Session) -> list[dict[str, Any]]:
    """One row per machine (FleetRow), by name, with its stored status: reads only (the
    status is judged when its inputs change, app.services.status)."""
    with session.begin():
        machines = [(m.id, m.name, m.created_at) for m in list_machines(session)]
        stored = statuses(session)
    rows = []
    for machine_id, name, created in sorted(machines, key=lambda m: m[1].casefold()):
        status = stored.get(machine_id) or unjudged(machine_id, created)
        with session.begin():
            last_run = latest_running(session, machine_id)
            ident = latest_snapshot(session, machine_id, identified=True)
            report = ident.identification if ident is not None else None
            last = last_measurement(session, machine_id)
        result = last_run[0].running_result if last_run is not None else None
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
                "identified_at": ident.taken_at if ident is not None else None,
            }
        )
    return rows
