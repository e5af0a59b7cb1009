"""Plotly figure of a free damped response: time histories of the chosen DOF (SI units)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from app.dynamics import DOF_NAMES

TRANSLATIONS = DOF_NAMES[:3]


def default_dofs(response: dict[str, Any], count: int = 6) -> list[str]:
    """The DOF with the largest peak amplitudes, translations and rotations alike."""
    peaks = {k: max((abs(v) for v in vals), default=0.0) for k, vals in response["q"].items()}
    moving = [k for k in response["dof_labels"] if peaks[k] > 0]
    trans = sorted(
        (k for k in moving if k.rsplit(".", 1)[1] in TRANSLATIONS), key=peaks.__getitem__
    )
    rots = sorted(
        (k for k in moving if k.rsplit(".", 1)[1] not in TRANSLATIONS), key=peaks.__getitem__
    )
    half = count // 2
    picked = trans[::-1][:half] + rots[::-1][: count - min(half, len(trans))]
    return [k for k in response["dof_labels"] if k in picked]


def response_figure(
    response: dict[str, Any],
    dofs: Sequence[str] | None,
    title: str,
    quantity: str = "q",
    envelope: float | None = None,
) -> go.Figure:
    """Time histories: translations (m or m/s) on top, rotations (rad or rad/s) below. With
    ``envelope`` (a decay rate α, 1/s) each curve gets its ±peak·e^(−αt) envelope."""
    chosen = list(dofs) if dofs else default_dofs(response)
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.08)
    t = response["t"]
    decay = np.exp(-envelope * np.asarray(t)) if envelope is not None else None
    traces: list[go.Scatter] = []
    rows: list[int] = []
    for label in chosen:
        row = 1 if label.rsplit(".", 1)[1] in TRANSLATIONS else 2
        values = response[quantity][label]
        # arrays: plotly validates them at once, a list item by item
        traces.append(go.Scatter(x=np.asarray(t), y=np.asarray(values), name=label, mode="lines"))
        rows.append(row)
        if decay is not None:
            peak = max((abs(v) for v in values), default=0.0)
            env = (peak * decay).tolist()
            style = {"dash": "dot", "width": 1, "color": "#888888"}
            rows.append(row)
            traces.append(
                go.Scatter(
                    x=t + t[::-1],
                    y=env + [-v for v in env[::-1]],
                    name=f"{label} envelope",
                    mode="lines",
                    line=style,
                    legendgroup="envelope",
                    showlegend=False,
                    hoverinfo="skip",
                )
            )
    fig.add_traces(traces, rows=rows, cols=[1] * len(rows))
    vel = quantity == "v"
    fig.update_yaxes(title_text="velocity, m/s" if vel else "displacement, m", row=1, col=1)
    fig.update_yaxes(title_text="angular velocity, rad/s" if vel else "rotation, rad", row=2, col=1)
    fig.update_xaxes(title_text="time, s", row=2, col=1)
    note = f", envelope of the dominant mode (α = {envelope:.3g} 1/s)" if envelope else ""
    fig.update_layout(title=f"{title}: free damped response{note}", legend={"orientation": "h"})
    return fig
