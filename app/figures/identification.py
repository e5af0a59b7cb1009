"""Plotly figure of an identification report: measured, identified-model and baseline
natural frequencies per measured mode (Hz)."""

from __future__ import annotations

from typing import Any

import plotly.graph_objects as go


def identification_figure(report: dict[str, Any], title: str) -> go.Figure:
    """Measured against identified-model and baseline frequencies, per measured mode."""
    rows = report["residuals"]
    x = [f"{i + 1} (mode {r['number']})" for i, r in enumerate(rows)]
    fig = go.Figure()
    fig.add_trace(
        go.Scatter(
            x=x,
            y=[r["measured_hz"] for r in rows],
            mode="markers",
            name="measured",
            marker={"size": 11, "symbol": "x"},
        )
    )
    fig.add_trace(
        go.Scatter(
            x=x,
            y=[r["model_hz"] for r in rows],
            mode="markers",
            name="identified model",
            marker={"size": 9},
        )
    )
    fig.add_trace(
        go.Scatter(
            x=x,
            y=[r["baseline_hz"] for r in rows],
            mode="markers",
            name="baseline",
            marker={"size": 7, "symbol": "circle-open"},
        )
    )
    fig.update_layout(title=f"{title}: measured and identified natural frequencies")
    fig.update_xaxes(title_text="measured mode", type="category")
    fig.update_yaxes(title_text="natural frequency, Hz", type="log")
    return fig
