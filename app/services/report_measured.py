"""What a snapshot's report says was measured: the running severity per measurement point
with its ISO zone, the machine's status with its reasons, the modal estimate paired with
the model, the identification's status words and the trend of the modes that changed.
Each is read from the service its API endpoint answers with (one source of truth); a part
the snapshot lacks is None, and the template says so in words."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import SnapshotRow
from app.dynamics.severity import SEVERITY_STANDARDS
from app.figures.trend import changed_most
from app.store.machines import machine_of
from app.store.measurements import latest_running
from app.store.snapshots import latest_snapshot

from . import condition, running
from .analysis import exact_modal
from .status import read_status

#: The trend table's columns: this many of the modes that moved furthest from the baseline.
TREND_MODES = 6

#: What each severity zone means (ISO 10816 / ISO 20816).
ZONE_MEANING = {
    "A": "new machine",
    "B": "unrestricted long-term operation",
    "C": "restricted operation",
    "D": "damage may occur",
}


def running_sections(session: Session, snapshot_id: int) -> list[dict[str, Any]]:
    """Each running measurement of the snapshot (GET …/snapshots/{id}/running): its files,
    speed (rpm), standard and the overall RMS velocity (mm/s) and zone of every record."""
    labels = {s.key: s.label for s in SEVERITY_STANDARDS}
    out = []
    for row, _ in running.list_for_snapshot(session, snapshot_id):
        result = row.running_result
        out.append(
            {
                "id": row.running_id,
                "files": [f["name"] for f in row.files or ()],
                "created_at": row.created_at,
                "result": result,
                "standard_label": labels.get(result["standard"], result["standard"]),
                "worst": next(
                    c for c in result["channels"] if c["channel"] == result["worst_channel"]
                ),
            }
        )
    return out


def status_section(session: Session, machine_id: int) -> dict[str, Any]:
    """The machine's status as GET …/machines/{id}/status answers it (the stored one: a
    report reads and writes nothing), and which snapshots' data it was judged on."""
    row = read_status(session, machine_id)
    with session.begin():
        last_run = latest_running(session, machine_id)
        ident = latest_snapshot(session, machine_id, identified=True)
        sources = {
            "running": None if last_run is None else _source(last_run[1]),
            "identification": None if ident is None else _source(ident),
        }
    return {
        "status": row.status,
        "reasons": list(row.reasons or ()),
        "updated_at": row.updated_at,
        **sources,
    }


def _source(snap: SnapshotRow) -> dict[str, Any]:
    return {"id": snap.id, "label": snap.label, "taken_at": snap.taken_at}


def estimate_section(
    session: Session, settings: Settings, snap: SnapshotRow
) -> dict[str, Any] | None:
    """The snapshot's stored modal estimate (GET …/snapshots/{id}/modal-estimate), each
    estimated mode beside the model mode it is paired with: the model's natural frequency
    (Hz) and damping ratio from the exact modes of the model the estimate was paired with
    (the snapshot's revision as designed). None: no estimate."""
    estimate = snap.modal_estimate
    if estimate is None:
        return None
    damped = exact_modal(session, settings, machine_of(session, snap, settings))["damped_modes"]
    by_number = {d.get("number"): d for d in damped}
    rows = []
    for m in estimate["modes"]:
        # by the paired mode's number; an estimate stored before numbers: its position
        k = m["model_mode"] - 1
        paired = by_number.get(m.get("number")) or (damped[k] if k < len(damped) else None)
        rows.append(
            {
                **m,
                "model_damping_ratio": None if paired is None else paired["damping_ratio"],
                "shift_percent": 100 * (m["frequency_hz"] / m["model_frequency_hz"] - 1),
            }
        )
    return {
        "band_hz": estimate["band_hz"],
        "estimated_by": estimate.get("estimated_by"),
        "warnings": estimate.get("warnings") or [],
        "modes": rows,
    }


def trend_section(
    session: Session, settings: Settings, machine_id: int, snap: SnapshotRow | None
) -> dict[str, Any] | None:
    """The trend (GET …/machines/{id}/trend) up to ``snap`` (None: every snapshot): the
    :data:`TREND_MODES` baseline modes that moved furthest (changed_most, as the trend
    chart orders them) and each snapshot's shift of them, %. None: no snapshot to show;
    ``other_revision``: ``snap`` is of another revision than the trend's baseline."""
    trend = condition.trend(session, settings, machine_id)
    rows = trend["snapshots"]
    if snap is not None:
        cut = next((k for k, s in enumerate(rows) if s["id"] == snap.id), len(rows) - 1)
        rows = rows[: cut + 1]
        if rows and rows[-1]["id"] == snap.id and rows[-1].get("note"):
            return {"other_revision": rows[-1]["note"], "baseline": trend["baseline"]}
    rows = [s for s in rows if s["modes"]]
    if not rows:
        return None
    shown = changed_most({"baseline": trend["baseline"], "snapshots": rows})[:TREND_MODES]
    by_number = {b["mode"]: b for b in trend["baseline"]["modes"]}
    table = []
    for s in rows:
        shifts = {m["baseline_mode"]: m["shift_percent"] for m in s["modes"]}
        table.append({**s, "shifts": [shifts.get(n) for n in shown]})
    return {
        "other_revision": None,
        "baseline": trend["baseline"],
        "modes": [by_number[n] for n in shown],
        "rows": table,
    }
