"""The printable report of a machine or of one snapshot: every figure gathered from the same
services the API answers with (one source of truth), rendered as HTML (Jinja2, escaped)."""

from __future__ import annotations

import json
from datetime import datetime
from functools import cache
from typing import TYPE_CHECKING, Any

import numpy as np
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import SnapshotRow, utcnow
from app.dynamics.identify import UNCERTAIN_MAC
from app.schemas import ModalRequest, UnbalanceRequest, ZonesRequest
from app.store import snapshots
from app.store.machines import get_revision

from . import condition, operating
from . import report_measured as measured
from .analysis import machine_modal

if TYPE_CHECKING:
    import jinja2


@cache
def _environment() -> jinja2.Environment:
    """The templates of app/templates, loaded on the first page (importing Jinja2 at every
    start cost 0.2 s)."""
    import jinja2

    return jinja2.Environment(
        loader=jinja2.PackageLoader("app", "templates"),
        autoescape=True,  # every value is escaped: names and notes are user input
    )


@cache
def _template(name: str = "report.html") -> jinja2.Template:
    return _environment().get_template(name)


def _modal_table(modal: dict[str, Any]) -> list[dict[str, Any]]:
    """One row a mode: undamped frequency and its damped root's f_n, ζ, settling time."""
    damped = modal["damped_modes"]
    elastic = [m for m in modal["modes"] if not m["rigid_body"]]
    rows = []
    for m in modal["modes"]:
        row: dict[str, Any] = {
            "number": m.get("number", m["index"]),
            "frequency_hz": m["frequency_hz"],
            "rigid": m["rigid_body"],
            "dominant_dof": m["dominant_dof"],
            "damped": None,
        }
        if not m["rigid_body"]:
            j = elastic.index(m)
            row["damped"] = damped[j] if j < len(damped) else None
        rows.append(row)
    return rows


def _operating(
    session: Session, settings: Settings, machine_id: int, revision: int, has_rotors: bool
) -> dict[str, Any] | None:
    """Resonance zones with the verdict, and the severity at the nominal speed (None when
    the machine has no rotors: nothing excites it)."""
    if not has_rotors:
        return None
    zones = operating.stored_dict(
        session, settings, machine_id, "resonance-zones", ZonesRequest(revision=revision)
    )[0]
    unbalance = operating.stored_dict(
        session, settings, machine_id, "unbalance", UnbalanceRequest(revision=revision)
    )[0]
    return {"zones": zones, "unbalance": unbalance}


def _comparison(
    session: Session, settings: Settings, machine_id: int, snap: SnapshotRow | None
) -> dict[str, Any] | None:
    """The snapshot against its baseline revision, modes paired by MAC (as the API)."""
    if snap is None:
        return None
    return condition.compare(session, settings, machine_id, snap.id, None)


def _definition_rows(definition: dict[str, Any]) -> dict[str, Any]:
    bodies = []
    for b in definition["bodies"]:
        inertia = np.asarray(b["inertia"], dtype=float)
        bodies.append(
            {
                "name": b["name"],
                "mass": b["mass"],
                "position": b.get("position", [0.0, 0.0, 0.0]),
                "principal": np.linalg.eigvalsh(0.5 * (inertia + inertia.T)).tolist(),
            }
        )
    return {
        "bodies": bodies,
        "elements": definition["elements"],
        "rotors": definition.get("rotors") or [],
    }


def _measured(
    session: Session,
    settings: Settings,
    machine_id: int,
    snap: SnapshotRow | None,
) -> dict[str, Any]:
    """The report's measured parts: the machine's status; for a snapshot its running
    severity and modal estimate (None for a machine's report); the trend up to it."""
    return {
        "status": measured.status_section(session, machine_id),
        "running": None if snap is None else measured.running_sections(session, snap.id),
        "estimate": None if snap is None else measured.estimate_section(session, settings, snap),
        "trend": measured.trend_section(session, settings, machine_id, snap),
        "zone_meaning": measured.ZONE_MEANING,
    }


def build(
    session: Session,
    settings: Settings,
    machine_id: int,
    snapshot_id: int | None = None,
) -> dict[str, Any]:
    """The report's content: the machine (or snapshot), its revision, definition, modes and
    damping, operating verdicts (the model), the status, and what was measured: the running
    severity, the modal estimate, the identification and the trend (:func:`_measured`)."""
    snap: SnapshotRow | None = None
    with session.begin():
        if snapshot_id is not None:
            snap = snapshots.get_snapshot(session, snapshot_id)
            machine_id = snap.machine_id
        current = get_revision(session, machine_id, None)
        revision = (
            current if snap is None else get_revision(session, machine_id, snap.revision.number)
        )
        every = snapshots.list_snapshots(session, machine_id)
    if snap is None:
        # the machine's newest snapshot of its current revision stands for its state
        own = [s for s in every if s.revision.number == revision.number]
        latest = own[-1] if own else None
    else:
        latest = snap
    modal = (
        snap.results
        if snap is not None
        else json.loads(
            machine_modal(session, settings, machine_id, ModalRequest(revision=revision.number))
        )
    )
    definition = revision.definition
    identified = next(
        (s for s in ([snap] if snap else reversed(every)) if s and s.identification),
        None,
    )
    return {
        "machine": {
            "id": machine_id,
            "name": definition["name"],
            "description": definition.get("description", ""),
        },
        "snapshot": snap,
        "revision": revision,
        "generated_at": utcnow(),
        "definition": _definition_rows(definition),
        "modes": _modal_table(modal),
        "rigid_body_modes": modal["rigid_body_modes"],
        "operating": _operating(
            session, settings, machine_id, revision.number, bool(definition.get("rotors"))
        ),
        "comparison": _comparison(session, settings, machine_id, latest),
        "compared_snapshot": latest,
        "identified": identified,
        "identification_doubts": (
            condition.doubts(identified.identification)
            if identified is not None and identified.identification
            else []
        ),
        **_measured(session, settings, machine_id, snap),
        "condition": (snap.condition if snap else {}),
        "uncertain_below": UNCERTAIN_MAC,
    }


def render(content: dict[str, Any], assets_versioned: Any) -> str:
    """The HTML page; asset URLs made versioned by ``assets_versioned`` (app.assets)."""
    html = _template().render(**content, fmt_date=_date)
    return str(assets_versioned(html))


def render_not_found(what: str, message: str, assets_versioned: Any) -> str:
    """The HTML page of a report that does not exist (``message``: which id)."""
    html = _template("not_found.html").render(what=what, message=message)
    return str(assets_versioned(html))


def _date(t: datetime | None) -> str:
    return "" if t is None else t.strftime("%Y-%m-%d %H:%M UTC")
