"""Alarm limits per machine and the machine's status (ok | warning | alarm) with reasons.

Three kinds of limit, each with a warning and an alarm threshold:

- ``severity``: the overall RMS velocity (10–1000 Hz, mm/s) of a channel in the latest
  running records; at or above a threshold. Target: a channel ``12+X``, a node ``12`` or
  ``*``. Without a stored limit the ISO zone boundaries of the records' standard apply:
  warning at B/C (restricted operation), alarm at C/D (damage may occur).
- ``factor``: an identified stiffness factor of an element group in the latest
  identification (only factors reported identifiable: a factor the data cannot pin down
  is no ground for an alarm); at or below a threshold. Target: a group name or ``*``.
  Without a stored limit the settings' defaults apply (FACTOR_WARNING 85 %, FACTOR_ALARM
  70 %), so worn isolators raise the status without anyone adding a limit.
- ``mode_shift``: the |frequency shift| (%) of a baseline mode tracked by MAC into the
  latest snapshot; at or above a threshold. Target: a baseline mode number or ``*``.

The most specific limit for a target wins (channel over node over ``*`` over default).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import AlarmLimitRow, MachineStatusRow, utcnow
from app.db.session import write_transaction
from app.dynamics import ModelError
from app.dynamics.identify import confident_groups
from app.dynamics.measurement import require_channel
from app.dynamics.severity import DEFAULT_STANDARD, SEVERITY_LIMITS
from app.schemas.alarms import LimitIn
from app.store import alarms as store
from app.store.alarms import StatusChange
from app.store.machines import get_machine
from app.store.measurements import latest_running
from app.store.snapshots import latest_snapshot

from .condition import compare

LEVELS = ("ok", "warning", "alarm")


# ----------------------------------------------------------------------------- limits


def check_limit(req: LimitIn) -> None:
    """The thresholds' order and the target's form for the kind; ModelError names the field."""
    w, a = req.warning, req.alarm
    if req.kind in ("severity", "mode_shift"):
        if not 0 < w <= a:
            raise ModelError.single("warning", "needs 0 < warning ≤ alarm (alarms at or above)")
    elif not 0 < a <= w:
        raise ModelError.single("alarm", "needs 0 < alarm ≤ warning (a factor alarms at or below)")
    t = req.target.strip()
    if req.kind == "severity" and t != "*" and not t.isdigit():
        require_channel(t, "target")
    if req.kind == "mode_shift" and t != "*" and not (t.isdigit() and int(t) > 0):
        raise ModelError.single("target", "must be a baseline mode number (1-based) or *")


def list_limits(session: Session, machine_id: int) -> list[AlarmLimitRow]:
    with session.begin():
        get_machine(session, machine_id)
        return store.list_limits(session, machine_id)


def create_limit(session: Session, machine_id: int, req: LimitIn, actor: str) -> AlarmLimitRow:
    check_limit(req)
    with session.begin():
        get_machine(session, machine_id)
        row = AlarmLimitRow(
            machine_id=machine_id,
            kind=req.kind,
            target=req.target.strip().upper() if req.kind == "severity" else req.target.strip(),
            warning=req.warning,
            alarm=req.alarm,
            created_by=actor,
        )
        return store.add_limit(session, row)


def update_limit(
    session: Session, machine_id: int, limit_id: int, req: LimitIn, actor: str
) -> AlarmLimitRow:
    check_limit(req)
    with session.begin():
        row = store.get_limit(session, machine_id, limit_id)
        row.kind = req.kind
        row.target = req.target.strip().upper() if req.kind == "severity" else req.target.strip()
        row.warning, row.alarm = req.warning, req.alarm
        row.created_by, row.created_at = actor, utcnow()
        session.flush()
        return row


def delete_limit(session: Session, machine_id: int, limit_id: int) -> None:
    with session.begin():
        store.delete_limit(session, machine_id, limit_id)


def latest_standard(session: Session, machine_id: int) -> str:
    """The severity standard of the machine's latest running records (or the default)."""
    with session.begin():
        last = latest_running(session, machine_id)
        return str(last[0].running_result["standard"]) if last is not None else DEFAULT_STANDARD


def default_limits(settings: Settings, standard: str = DEFAULT_STANDARD) -> list[LimitIn]:
    """The defaults: the ISO zone boundaries of ``standard`` (warning at B/C, alarm at C/D,
    mm/s RMS) and the settings' identified-factor limits (at or below)."""
    _, bc, cd = SEVERITY_LIMITS[standard]
    return [
        LimitIn(kind="severity", target="*", warning=bc, alarm=cd),
        LimitIn(
            kind="factor", target="*", warning=settings.factor_warning, alarm=settings.factor_alarm
        ),
    ]


def limits_and_defaults(
    session: Session, settings: Settings, machine_id: int
) -> tuple[list[AlarmLimitRow], list[LimitIn]]:
    """The machine's stored limits, and the defaults (its latest records' standard)."""
    rows = list_limits(session, machine_id)
    return rows, default_limits(settings, latest_standard(session, machine_id))


# ----------------------------------------------------------------------------- status


def _pick(limits: Sequence[Any], kind: str, targets: Sequence[str]) -> Any | None:
    """The most specific limit of ``kind`` for the first matching of ``targets``."""
    for t in targets:
        for lim in limits:
            if lim.kind == kind and lim.target == t:
                return lim
    return None


def _level(value: float, lim: Any, below: bool) -> str:
    if below:
        return "alarm" if value <= lim.alarm else "warning" if value <= lim.warning else "ok"
    return "alarm" if value >= lim.alarm else "warning" if value >= lim.warning else "ok"


def _severity_reasons(
    result: dict[str, Any], limits: Sequence[Any], defaults: Sequence[LimitIn]
) -> list[dict[str, Any]]:
    out = []
    for c in result["channels"]:
        # a channel's k-th record (1+Z#2) falls under the channel's limit too
        targets = [c["channel"], c["channel"].split("#")[0], str(c["node"]), "*"]
        lim = _pick(limits, "severity", targets) or _pick(defaults, "severity", ["*"])
        assert lim is not None
        v = c["velocity_rms_mm_s"]
        level = _level(v, lim, below=False)
        if level == "ok":
            continue
        where = f"{c['channel']} ({c['label'] or c['body']})"
        source = "" if isinstance(lim, AlarmLimitRow) else f" ({result['standard']} zone boundary)"
        thr = lim.alarm if level == "alarm" else lim.warning
        out.append(
            {
                "level": level,
                "kind": "severity",
                "target": c["channel"],
                "value": v,
                "limit": thr,
                "text": f"Vibration at {where} is {v:.2f} mm/s RMS (zone {c['zone']}), at or "
                f"above the {level} limit of {thr:g} mm/s{source}.",
            }
        )
    return out


def _factor_reasons(
    report: dict[str, Any], limits: Sequence[Any], defaults: Sequence[LimitIn]
) -> list[dict[str, Any]]:
    out = []
    for g in confident_groups(report):  # only confident answers raise an alarm
        lim = _pick(limits, "factor", [g["group"], "*"]) or _pick(defaults, "factor", ["*"])
        if lim is None:
            continue
        v = float(g["stiffness_factor"])
        level = _level(v, lim, below=True)
        if level == "ok":
            continue
        thr = lim.alarm if level == "alarm" else lim.warning
        out.append(
            {
                "level": level,
                "kind": "factor",
                "target": g["group"],
                "value": v,
                "limit": thr,
                "text": f"Element group {g['group']} is identified at {100 * v:.0f} % of "
                f"its stiffness when new, at or below the {level} limit of {100 * thr:g} %"
                + ("." if isinstance(lim, AlarmLimitRow) else " (the default limit)."),
            }
        )
    return out


def _shift_reasons(pairs: Sequence[dict[str, Any]], limits: Sequence[Any]) -> list[dict[str, Any]]:
    out = []
    for p in pairs:
        lim = _pick(limits, "mode_shift", [str(p["mode_a"]), "*"])
        if lim is None:
            continue
        v = abs(float(p["shift_percent"]))
        level = _level(v, lim, below=False)
        if level == "ok":
            continue
        thr = lim.alarm if level == "alarm" else lim.warning
        out.append(
            {
                "level": level,
                "kind": "mode_shift",
                "target": str(p["mode_a"]),
                "value": v,
                "limit": thr,
                "text": f"Mode {p['mode_a']} ({p['frequency_a_hz']:.2f} Hz at the baseline) "
                f"is now at {p['frequency_b_hz']:.2f} Hz, a shift of "
                f"{p['shift_percent']:+.1f} %, beyond the {level} limit of ±{thr:g} %.",
            }
        )
    return out


def evaluate(session: Session, settings: Settings, machine_id: int) -> list[dict[str, Any]]:
    """Every reason for a warning or an alarm on the machine's latest data, worst first."""
    limits = list_limits(session, machine_id)
    reasons: list[dict[str, Any]] = []
    with session.begin():
        last_run = latest_running(session, machine_id)
        ident = latest_snapshot(session, machine_id, identified=True)
        report = dict(ident.identification) if ident and ident.identification else None
        latest = latest_snapshot(session, machine_id, identified=False)
        latest_id = latest.id if latest is not None else None
    if last_run is not None:
        result = last_run[0].running_result
        reasons += _severity_reasons(result, limits, default_limits(settings, result["standard"]))
    if report is not None:
        reasons += _factor_reasons(report, limits, default_limits(settings))
    if latest_id is not None and any(lim.kind == "mode_shift" for lim in limits):
        cmp = compare(session, settings, machine_id, latest_id, None)
        reasons += _shift_reasons(cmp["pairs"], limits)
    reasons.sort(key=lambda r: -LEVELS.index(r["level"]))
    return reasons


def worst(reasons: Sequence[dict[str, Any]]) -> str:
    return max((r["level"] for r in reasons), key=LEVELS.index, default="ok")


def refresh(
    session: Session,
    settings: Settings,
    machine_id: int,
    on_change: Callable[[Session, StatusChange], object] | None = None,
) -> tuple[MachineStatusRow, StatusChange | None]:
    """Evaluate the machine's status and store it; the change when it differs from the
    stored one (a machine never evaluated counts as ok). ``on_change`` runs in the same
    transaction as the write (the webhooks' outbox: no change is stored without it)."""
    reasons = evaluate(session, settings, machine_id)
    status = worst(reasons)
    # serialised per machine (BEGIN IMMEDIATE on SQLite, the machine's row locked on
    # PostgreSQL): two refreshes never both see the old status and both notify
    with write_transaction(session):
        row, change = store.write_status(session, machine_id, status, reasons)
        if change is not None and on_change is not None:
            on_change(session, change)
        return row, change
