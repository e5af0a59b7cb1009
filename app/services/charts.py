"""Charts of stored machines: results through the analysis cache, figures from app.charts."""

from __future__ import annotations

import json
import math
from typing import Any, Literal

from sqlalchemy.orm import Session

from app import charts
from app.config import Settings
from app.dynamics import DOF_NAMES, Issue, ModelError
from app.schemas import ModalRequest, ResponseRequest

from .analysis import machine_modal, machine_response
from .common import validated
from .machines import machine_with_definition, read_revision
from .snapshots import list_snapshots

ChartKind = Literal["frequencies", "mode", "response", "snapshots"]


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
    """The Plotly figure JSON (``{"data": [...], "layout": {...}}``) of a chart."""
    revision = params.get("revision")
    if revision is None:
        _, rev = machine_with_definition(session, machine_id)
    else:
        rev = read_revision(session, machine_id, revision)
    title = rev.definition["name"]
    # check what the definition alone decides before computing (a failed request caches nothing)
    labels = [f"{b['name']}.{d}" for b in rev.definition["bodies"] for d in DOF_NAMES]
    index = params.get("index", 1)
    if kind == "mode" and not 1 <= index <= len(labels):
        raise ModelError.single(
            "index", f"must be between 1 and {len(labels)} (the number of modes)"
        )
    unknown = [d for d in params.get("dofs") or [] if d not in labels]
    if kind == "response" and unknown:
        raise ModelError.single("dofs", f"unknown DOF label(s): {', '.join(unknown)}")
    if kind == "snapshots":
        return str(charts.snapshots_figure(list_snapshots(session, machine_id), title).to_json())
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
        return str(charts.response_figure(doc, dofs, title, params.get("quantity", "q")).to_json())
    modal = json.loads(
        machine_modal(
            session,
            settings,
            machine_id,
            ModalRequest(method=params.get("method", "exact"), revision=rev.number),
        )
    )
    if kind == "frequencies":
        return str(charts.frequencies_figure(modal, title).to_json())
    machine = validated(rev.definition, settings)
    return str(charts.mode_figure(machine, modal, index, params.get("scale")).to_json())
