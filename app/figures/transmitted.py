"""Plotly figure of the forces into the floor
(:class:`~app.dynamics.transmitted.TransmittedResult`): the floor total per axis (N) and the
transmissibility against drive speed (rpm), the resonance zones shaded and the nominal
speed marked."""

from __future__ import annotations

from typing import Any

import numpy as np
import plotly.graph_objects as go

from app.dynamics.transmitted import AXES, TransmittedResult
from app.dynamics.zones import ZonesResult

from .zones import nominal_line, zone_shapes


def transmitted_figure(tr: TransmittedResult, zones: ZonesResult, title: str) -> go.Figure:
    """Floor total force per axis (N, left, log) and transmissibility (right, log) against
    drive speed, with T = 1, the resonance zones shaded and the nominal speed marked."""
    rpm = np.asarray(tr.speed_rpm)
    traces = [
        go.Scatter(x=rpm, y=np.asarray(tr.floor_total_n[a]), mode="lines", name=f"floor {a}, N")
        for a in AXES
        if any(v > 0 for v in tr.floor_total_n[a])
    ]
    traces.append(
        go.Scatter(
            x=rpm,
            y=np.asarray(tr.transmissibility),
            mode="lines",
            name="transmissibility",
            yaxis="y2",
            line={"dash": "dot", "color": "#444444"},
        )
    )
    fig = go.Figure(data=traces)
    shapes = [*zone_shapes(zones, tr.speed_rpm), _unity(), nominal_line(tr.nominal_rpm)]
    fig.update_layout(
        shapes=shapes,
        title=f"{title}: forces into the floor; resonance zones shaded",
        xaxis={"title": {"text": "drive speed, rpm"}},
        yaxis={"title": {"text": "force into the floor (peak), N"}, "type": "log"},
        yaxis2={
            "title": {"text": "transmissibility"},
            "type": "log",
            "overlaying": "y",
            "side": "right",
        },
        legend={"x": 1.08},
    )
    return fig


def _unity() -> dict[str, Any]:
    """A dashed line at transmissibility 1 (isolation begins below it)."""
    return {
        "type": "line",
        "xref": "x domain",
        "yref": "y2",
        "x0": 0,
        "x1": 1,
        "y0": 1,
        "y1": 1,
        "line": {"dash": "dash", "width": 1, "color": "#777777"},
    }
