"""Charts of stored machines: results through the analysis cache, figures from app.figures."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any, Literal

import plotly.graph_objects as go
from sqlalchemy.orm import Session

from app import figures
from app.config import Settings
from app.db.models import RevisionRow
from app.dynamics import Issue, ModelError
from app.dynamics.model import dof_labels
from app.dynamics.response import dominant_decay_rate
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


@dataclass(frozen=True)
class _Chart:
    """What one chart is drawn from: the machine, the revision drawn, the chart's kind and
    query parameters, and the title (the machine's name)."""

    session: Session
    settings: Settings
    machine_id: int
    rev: RevisionRow
    kind: ChartKind
    params: dict[str, Any]

    @property
    def title(self) -> str:
        return str(self.rev.definition["name"])


def _draw(
    session: Session,
    settings: Settings,
    machine_id: int,
    rev: RevisionRow,
    kind: ChartKind,
    params: dict[str, Any],
) -> str:
    _check_definition_params(rev, kind, params)
    chart = _Chart(session, settings, machine_id, rev, kind, params)
    if kind in ("snapshots", "compare", "mac", "trend", "identification"):
        figure = _condition_figure(chart)
    elif kind == "response":
        figure = _response_figure(chart)
    else:
        figure = _modal_figure(chart)
    return figures.figure_json(figure)


def _check_definition_params(rev: RevisionRow, kind: ChartKind, params: dict[str, Any]) -> None:
    """Check what the definition alone decides before computing (a failed request caches
    nothing): the mode index and the DOF labels."""
    labels = dof_labels([b["name"] for b in rev.definition["bodies"]])
    index = params.get("index", 1)
    if kind in ("mode", "energy") and not 1 <= index <= len(labels):
        raise ModelError.single(
            "index", f"must be between 1 and {len(labels)} (the number of modes)"
        )
    unknown = [d for d in params.get("dofs") or [] if d not in labels]
    if kind == "response" and unknown:
        raise ModelError.single("dofs", f"unknown DOF label(s): {', '.join(unknown)}")


def _condition_figure(chart: _Chart) -> go.Figure:
    """The charts of stored snapshots: snapshots, compare, mac, trend, identification."""
    session, settings, machine_id = chart.session, chart.settings, chart.machine_id
    kind, params, title = chart.kind, chart.params, chart.title
    if kind == "snapshots":
        with session.begin():
            rows = snapshots.list_snapshots(session, machine_id)
        return figures.snapshots_figure(rows, title)
    if kind in ("compare", "mac"):
        if params.get("a") is None:
            raise ModelError.single("a", "required: a snapshot id of this machine")
        cmp = condition.compare(session, settings, machine_id, params["a"], params.get("b"))
        if kind == "compare":
            return figures.compare_figure(cmp, title)
        return figures.mac_figure(cmp, title)
    if kind == "trend":
        return figures.trend_figure(condition.trend(session, settings, machine_id), title)
    if params.get("a") is None:
        raise ModelError.single("a", "required: the snapshot whose identification to show")
    with session.begin():
        snap = snapshots.get_snapshot(session, params["a"])
    if snap.machine_id != machine_id or not snap.identification:
        raise ModelError.single("a", f"snapshot {snap.id} of this machine has no identification")
    return figures.identification_figure(snap.identification, title)


def _response_figure(chart: _Chart) -> go.Figure:
    """The free response's time histories (through the cache), with the dominant mode's
    envelope when asked."""
    session, settings, machine_id = chart.session, chart.settings, chart.machine_id
    rev, params = chart.rev, chart.params
    req = ResponseRequest(
        initial=parse_assignments(params.get("initial", []), "initial"),
        initial_velocity=parse_assignments(params.get("initial_velocity", []), "initial_velocity"),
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
    return figures.response_figure(doc, dofs, chart.title, params.get("quantity", "q"), alpha)


def _modal_figure(chart: _Chart) -> go.Figure:
    """The charts of the modal analysis (through the cache): frequencies, energy, mode."""
    session, settings, rev, params = chart.session, chart.settings, chart.rev, chart.params
    kind, title = chart.kind, chart.title
    modal = json.loads(
        machine_modal(
            session,
            settings,
            chart.machine_id,
            ModalRequest(method=params.get("method", "exact"), revision=rev.number),
        )
    )
    index = params.get("index", 1)
    if kind == "frequencies":
        return figures.frequencies_figure(modal, title)
    if kind == "energy":
        return figures.energy_figure(modal, index, title)
    machine = machine_of(session, rev, settings)
    return figures.mode_figure(machine, modal, index, params.get("scale"), params.get("frames", 24))
