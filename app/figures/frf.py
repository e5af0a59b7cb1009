"""Plotly Bode figure of an FRF (:class:`~app.dynamics.frf.FrfResult`): magnitude and phase
against frequency (Hz), natural frequencies marked."""

from __future__ import annotations

import copy
import functools
from typing import Any

import plotly.graph_objects as go
from plotly.subplots import make_subplots

from app.dynamics.frf import FrfResult


@functools.cache
def _bode_axes() -> dict[str, Any]:
    """The layout of the Bode chart's two subplots (magnitude over phase, shared x), built
    once: make_subplots took half the chart's time, and it is the same every time."""
    grid = make_subplots(
        rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.08, row_heights=[0.65, 0.35]
    )
    layout: dict[str, Any] = grid.layout.to_plotly_json()
    return layout


def bode_figure(frf: FrfResult, title: str) -> go.Figure:
    """FRF magnitude (log) and phase against frequency, natural frequencies marked.

    Built from plain data without plotly's per-property validation (``_validate=False``):
    validating it took 10× the FRF itself; test_chart_cache checks the document against
    the validated figure's."""
    f = frf.frequency_hz
    traces: list[dict[str, Any]] = []
    for out in frf.outputs:
        common = {"x": f, "name": out.label, "mode": "lines", "legendgroup": out.label}
        traces.append({"type": "scatter", **common, "y": out.magnitude, "xaxis": "x", "yaxis": "y"})
        traces.append(
            {
                "type": "scatter",
                **common,
                "showlegend": False,
                "y": out.phase_deg,
                "xaxis": "x2",
                "yaxis": "y2",
            }
        )
    layout = copy.deepcopy(_bode_axes())
    # every marker in the one layout (an add_vline each re-validated the whole layout: 16
    # of them were 92 % of the chart's time); a line over both subplots' heights
    style = {"dash": "dot", "width": 1, "color": "#999999"}
    layout["shapes"] = [
        {
            "type": "line",
            "xref": xref,
            "yref": f"{yref} domain",
            "x0": fn,
            "x1": fn,
            "y0": 0,
            "y1": 1,
            "line": style,
        }
        for fn in frf.natural_frequencies_hz
        for xref, yref in (("x", "y"), ("x2", "y2"))
    ]
    layout["xaxis"] |= {"type": "log"}
    layout["xaxis2"] |= {"type": "log", "title": {"text": "frequency, Hz"}}
    layout["yaxis"] |= {"type": "log", "title": {"text": f"{frf.kind}, {frf.unit}"}}
    layout["yaxis2"] |= {"title": {"text": "phase, °"}, "range": [-180, 180], "dtick": 90}
    layout["title"] = {"text": f"{title}: FRF ({frf.kind}); natural frequencies dotted"}
    return go.Figure(data=traces, layout=layout, _validate=False)
