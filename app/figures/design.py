"""Plotly figure of an isolator design: the Campbell diagram before (grey) and after
(coloured) the factors, with the order lines (:class:`~app.dynamics.campbell.CampbellResult`
of each). Frequencies in Hz against drive speed in rpm."""

from __future__ import annotations

import plotly.graph_objects as go

from app.dynamics.campbell import CampbellResult

from .campbell import campbell_figure


def design_campbell_figure(before: CampbellResult, after: CampbellResult, title: str) -> go.Figure:
    """The design's Campbell diagram (its modes, order lines and critical speeds) over the
    machine's modes as defined, thin and grey."""
    fig = campbell_figure(after, title)
    for m in sorted(before.modes, key=lambda m: m.number):
        fig.add_trace(
            go.Scatter(
                x=m.speed_rpm,
                y=m.frequency_hz,
                mode="lines",
                line={"color": "#9a9a9a", "width": 1},
                name=f"mode {m.number} before",
                legendgroup="before",
                legendgrouptitle={"text": "as defined"},
            )
        )
    fig.update_layout(title=f"{title}: Campbell diagram before (grey) and after the design")
    return fig
