"""Charts of stored machines: results through the analysis cache, figures from app.charts."""

from __future__ import annotations

import json
import math
from typing import Any, Literal

import numpy as np
from sqlalchemy.orm import Session

from app import charts
from app.config import Settings
from app.dynamics import Issue, Machine, ModelError, assemble
from app.dynamics.model import dof_labels
from app.dynamics.response import initial_vector
from app.schemas import ModalRequest, ResponseRequest

from . import condition
from .analysis import machine_modal, machine_response
from .common import validated
from .machines import machine_with_definition, read_revision
from .snapshots import get_snapshot, list_snapshots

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
        return str(charts.snapshots_figure(list_snapshots(session, machine_id), title).to_json())
    if kind in ("compare", "mac"):
        if params.get("a") is None:
            raise ModelError.single("a", "required: a snapshot id of this machine")
        cmp = condition.compare(session, settings, machine_id, params["a"], params.get("b"))
        figure = (
            charts.compare_figure(cmp, title)
            if kind == "compare"
            else charts.mac_figure(cmp, title)
        )
        return str(figure.to_json())
    if kind == "trend":
        return str(
            charts.trend_figure(condition.trend(session, settings, machine_id), title).to_json()
        )
    if kind == "identification":
        if params.get("a") is None:
            raise ModelError.single("a", "required: the snapshot whose identification to show")
        snap = get_snapshot(session, params["a"])
        if snap.machine_id != machine_id or not snap.identification:
            raise ModelError.single(
                "a", f"snapshot {snap.id} of this machine has no identification"
            )
        return str(charts.identification_figure(snap.identification, title).to_json())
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
            machine = validated(rev.definition, settings)
            alpha = dominant_decay_rate(machine, modal, req.initial, req.initial_velocity)
        figure = charts.response_figure(doc, dofs, title, params.get("quantity", "q"), alpha)
        return str(figure.to_json())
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
    if kind == "energy":
        return str(charts.energy_figure(modal, index, title).to_json())
    machine = validated(rev.definition, settings)
    figure = charts.mode_figure(
        machine, modal, index, params.get("scale"), params.get("frames", 24)
    )
    return str(figure.to_json())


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
