"""Charts of stored machines: results through the analysis cache, figures from app.charts."""

from __future__ import annotations

import json
import math
from typing import Any, Literal

import numpy as np
from sqlalchemy.orm import Session

from app import charts
from app.config import Settings
from app.db.models import RevisionRow
from app.dynamics import Issue, Machine, ModelError, assemble
from app.dynamics.model import dof_labels
from app.dynamics.response import initial_vector
from app.schemas import ModalRequest, ResponseRequest
from app.store import cache, snapshots
from app.store.machines import get_revision, machine_of

from . import condition
from .analysis import Lookup, lookup, machine_modal, machine_response

ChartKind = Literal[
    "frequencies",
    "mode",
    "energy",
    "response",
    "snapshots",
    "compare",
    "mac",
    "trend",
    "identification",
]


#: Bump when a figure's drawing changes, so cached charts are drawn again (the analyses
#: they draw are keyed by the core's results version already, in cache.request_hash).
CHARTS_VERSION = "1"

#: Charts drawn from one revision's analyses: cached with them (same cache, keyed by the
#: revision's content hash, so an edit gives new keys and the prune drops the old ones),
#: with the query parameters each depends on. The snapshot charts draw stored snapshots,
#: not an analysis of the definition, and are drawn on each request.
CACHED_CHARTS: dict[str, tuple[str, ...]] = {
    "frequencies": ("method",),
    "energy": ("method", "index"),
    "mode": ("method", "index", "scale", "frames"),
    "response": (
        "initial",
        "initial_velocity",
        "t_end",
        "samples",
        "dofs",
        "quantity",
        "envelope",
    ),
}


def chart_cache_key(kind: str, params: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """The cache kind and parameters of a chart: ``chart:KIND`` and the figure's inputs."""
    return f"chart:{kind}", {"charts": CHARTS_VERSION, **params}


def store_chart(
    session: Session,
    settings: Settings,
    definition_hash: str,
    kind: str,
    params: dict[str, Any],
    text: str,
) -> None:
    """Keep a chart's final JSON text with the analyses of the same definition."""
    cache_kind, key = chart_cache_key(kind, params)
    cache.store(
        session, definition_hash, cache.request_hash(cache_kind, key), cache_kind, text, settings
    )


def _figure_params(kind: str, params: dict[str, Any]) -> dict[str, Any]:
    return {name: params.get(name) for name in CACHED_CHARTS[kind]}


def lookup_chart(
    session: Session, machine_id: int, kind: ChartKind, params: dict[str, Any]
) -> Lookup | None:
    """The cache look-up of a chart drawn from analyses (one indexed query, cheap enough
    for the event loop); None for the charts that are not cached. NotFound for an unknown
    machine or revision."""
    if kind not in CACHED_CHARTS:
        return None
    cache_kind, key = chart_cache_key(kind, _figure_params(kind, params))
    return lookup(session, machine_id, params.get("revision"), cache_kind, key)


def parse_assignments(values: list[str], path: str) -> dict[str, float]:
    """``["frame.x=0.001", …]`` → ``{"frame.x": 0.001}``; ModelError names the bad item."""
    out: dict[str, float] = {}
    issues = []
    for j, text in enumerate(values):
        label, sep, value = text.partition("=")
        try:
            number = float(value) if sep else math.nan
        except ValueError:
            number = math.nan
        if not sep or not math.isfinite(number):
            issues.append(
                Issue(f"{path}[{j}]", f"{text!r}: expected LABEL=NUMBER, e.g. frame.x=0.001")
            )
        else:
            out[label.strip()] = number
    if issues:
        raise ModelError(issues)
    return out


def chart_json(
    session: Session,
    settings: Settings,
    machine_id: int,
    kind: ChartKind,
    params: dict[str, Any],
) -> str:
    """The Plotly figure JSON (``{"data": [...], "layout": {...}}``) of a chart, drawn now;
    a chart drawn from analyses is then kept in the cache (see :func:`lookup_chart`)."""
    with session.begin():
        rev = get_revision(session, machine_id, params.get("revision"))
    text = _draw(session, settings, machine_id, rev, kind, params)
    if kind in CACHED_CHARTS:
        # keyed by the revision drawn (an edit since the look-up gets its own key)
        store_chart(session, settings, rev.content_hash, kind, _figure_params(kind, params), text)
    return text


def _draw(
    session: Session,
    settings: Settings,
    machine_id: int,
    rev: RevisionRow,
    kind: ChartKind,
    params: dict[str, Any],
) -> str:
    title = rev.definition["name"]
    # check what the definition alone decides before computing (a failed request caches nothing)
    labels = dof_labels([b["name"] for b in rev.definition["bodies"]])
    index = params.get("index", 1)
    if kind in ("mode", "energy") and not 1 <= index <= len(labels):
        raise ModelError.single(
            "index", f"must be between 1 and {len(labels)} (the number of modes)"
        )
    unknown = [d for d in params.get("dofs") or [] if d not in labels]
    if kind == "response" and unknown:
        raise ModelError.single("dofs", f"unknown DOF label(s): {', '.join(unknown)}")
    if kind == "snapshots":
        with session.begin():
            rows = snapshots.list_snapshots(session, machine_id)
        return charts.figure_json(charts.snapshots_figure(rows, title))
    if kind in ("compare", "mac"):
        if params.get("a") is None:
            raise ModelError.single("a", "required: a snapshot id of this machine")
        cmp = condition.compare(session, settings, machine_id, params["a"], params.get("b"))
        figure = (
            charts.compare_figure(cmp, title)
            if kind == "compare"
            else charts.mac_figure(cmp, title)
        )
        return charts.figure_json(figure)
    if kind == "trend":
        return charts.figure_json(
            charts.trend_figure(condition.trend(session, settings, machine_id), title)
        )
    if kind == "identification":
        if params.get("a") is None:
            raise ModelError.single("a", "required: the snapshot whose identification to show")
        with session.begin():
            snap = snapshots.get_snapshot(session, params["a"])
        if snap.machine_id != machine_id or not snap.identification:
            raise ModelError.single(
                "a", f"snapshot {snap.id} of this machine has no identification"
            )
        return charts.figure_json(charts.identification_figure(snap.identification, title))
    if kind == "response":
        req = ResponseRequest(
            initial=parse_assignments(params.get("initial", []), "initial"),
            initial_velocity=parse_assignments(
                params.get("initial_velocity", []), "initial_velocity"
            ),
            t_end=params["t_end"],
            samples=params["samples"],
            revision=rev.number,
        )
        doc = json.loads(machine_response(session, settings, machine_id, req))
        dofs = params.get("dofs") or None
        alpha = None
        if params.get("envelope"):
            modal = json.loads(
                machine_modal(session, settings, machine_id, ModalRequest(revision=rev.number))
            )
            machine = machine_of(session, rev, settings)
            alpha = dominant_decay_rate(machine, modal, req.initial, req.initial_velocity)
        figure = charts.response_figure(doc, dofs, title, params.get("quantity", "q"), alpha)
        return charts.figure_json(figure)
    modal = json.loads(
        machine_modal(
            session,
            settings,
            machine_id,
            ModalRequest(method=params.get("method", "exact"), revision=rev.number),
        )
    )
    if kind == "frequencies":
        return charts.figure_json(charts.frequencies_figure(modal, title))
    if kind == "energy":
        return charts.figure_json(charts.energy_figure(modal, index, title))
    machine = machine_of(session, rev, settings)
    figure = charts.mode_figure(
        machine, modal, index, params.get("scale"), params.get("frames", 24)
    )
    return charts.figure_json(figure)


def dominant_decay_rate(
    machine: Machine,
    modal: dict[str, Any],
    initial: dict[str, float],
    initial_velocity: dict[str, float],
) -> float | None:
    """Decay rate α (1/s) of the elastic mode holding most of the initial energy
    ½(ω² a² + b²), a = vᵀM q(0), b = vᵀM q̇(0); None if nothing moves."""
    mats = assemble(machine, sparse=False)
    q0 = initial_vector(machine, initial, "initial")
    v0 = initial_vector(machine, initial_velocity, "initial_velocity")
    elastic = [m for m in modal["modes"] if not m["rigid_body"]]
    if not elastic or not modal["damped_modes"]:
        return None
    V = np.array([m["shape"] for m in elastic]).T
    w = np.array([m["omega_rad_s"] for m in elastic])
    a, b = V.T @ (mats.M @ q0), V.T @ (mats.M @ v0)
    energy = 0.5 * (w**2 * a**2 + b**2)
    if not np.any(energy > 0):
        return None
    target = float(w[int(np.argmax(energy))]) / (2 * np.pi)
    nearest = min(modal["damped_modes"], key=lambda d: abs(d["natural_frequency_hz"] - target))
    return float(nearest["decay_rate_per_s"])
