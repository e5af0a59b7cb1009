"""Plotly figure of the unbalance response (:class:`~app.dynamics.unbalance.UnbalanceResult`):
velocity RMS (mm/s) against drive speed (rpm) with the severity limits, the resonance zones
and the nominal speed."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import plotly.graph_objects as go

from app.dynamics.unbalance import UnbalanceResult
from app.dynamics.zones import ZonesResult

from .zones import nominal_line, zone_shapes

Marks = tuple[list[dict[str, Any]], list[dict[str, Any]]]


def unbalance_figure(unb: UnbalanceResult, zones: ZonesResult, title: str) -> go.Figure:
    """Velocity RMS (mm/s, worst direction) at each point against drive speed, severity
    limits, resonance zones shaded and the nominal speed marked."""
    rpm = unb.speed_rpm
    fig = go.Figure(
        data=[
            go.Scatter(
                x=np.asarray(rpm),  # arrays: validated at once, not item by item
                y=np.asarray(p.velocity_rms_max_mm_s),
                mode="lines",
                name=f"{p.label} ({p.nominal_zone} at nominal)",
            )
            for p in unb.points
        ]
    )
    # every shape and label in one layout update (an add_vrect/add_hline each re-validates
    # the whole layout: with FD-3's 36 zones that was 1.1 s of the chart's 1.2 s)
    shapes = zone_shapes(zones, rpm)
    limit_shapes, annotations = _severity_limits(unb)
    nominal_shape, nominal_note = _nominal_speed(unb)
    shapes += limit_shapes + nominal_shape
    annotations += nominal_note
    fig.update_layout(shapes=shapes, annotations=annotations)
    fig.update_layout(title=f"{title}: unbalance response ({unb.standard}); resonance zones shaded")
    fig.update_xaxes(title_text="drive speed, rpm")
    low, high = _velocity_range(unb)
    fig.update_yaxes(
        title_text="velocity RMS, mm/s", type="log", range=[np.log10(low), np.log10(high)]
    )
    return fig


#: The velocity axis spans at most this ratio below its top: the response near standstill
#: (which falls like speed²) would otherwise stretch it to 1e-6 mm/s.
VELOCITY_DECADES = 1e3


def _velocity_range(unb: UnbalanceResult) -> tuple[float, float]:
    """The y range (mm/s): from a tenth of the lowest severity limit (or a thousandth of
    the top, if lower) up to every curve's largest value and every limit, with a factor
    2 to spare, so that no limit's label is clipped and the range that matters fills the
    chart; the curves' smaller values near standstill lie below it (zoom out to see)."""
    limits = unb.zone_limits_mm_s
    values = [x for p in unb.points for x in p.velocity_rms_max_mm_s if x > 0]
    high = max([*values, max(limits.values())]) * 2
    floor = min(min(limits.values()) / 10, high / VELOCITY_DECADES)
    low = max(min([*values, min(limits.values())]) / 2, floor)
    return low, high


def _severity_limits(unb: UnbalanceResult) -> Marks:
    """A dashed line across the chart at each zone boundary (mm/s), its label on it."""
    shapes: list[dict[str, Any]] = []
    annotations: list[dict[str, Any]] = []
    for name, v in unb.zone_limits_mm_s.items():
        shapes.append(
            {
                "type": "line",
                "xref": "x domain",
                "yref": "y",
                "x0": 0,
                "x1": 1,
                "y0": v,
                "y1": v,
                "line": {"dash": "dash", "width": 1, "color": "#777777"},
            }
        )
        # an annotation on a log axis is placed at log10 of the value (a shape is not)
        annotations.append(
            {
                "text": f"severity zone {name} {v} mm/s",
                "showarrow": False,
                "xref": "x domain",
                "yref": "y",
                "x": 0,
                "y": math.log10(v),
                "xanchor": "left",
                "yanchor": "bottom",
            }
        )
    return shapes, annotations


def _nominal_speed(unb: UnbalanceResult) -> Marks:
    """A solid line at the nominal drive speed, labelled with every rotor's own speed."""
    nominal = unb.nominal_rpm
    line = nominal_line(nominal)
    note = {
        "text": f"nominal {nominal:.0f} rpm ("
        + ", ".join(f"{body} {rpm:.0f} rpm" for body, rpm in unb.nominal_rotor_rpm.items())
        + ")",
        "showarrow": False,
        "xref": "x",
        "yref": "y domain",
        "x": nominal,
        "y": 1,
        "xanchor": "left",
        "yanchor": "top",
    }
    return [line], [note]
