"""Plotly figure of an experimental modal analysis: the stabilisation diagram (Hz against
model order)."""

from __future__ import annotations

from typing import Any

import numpy as np
import plotly.graph_objects as go


def stabilisation_figure(ema: dict[str, Any], title: str) -> go.Figure:
    """Stabilisation diagram of an experimental modal analysis (``EmaResult.to_dict()``):
    every physical pole's natural frequency against the LSCF model order, stable poles
    (frequency, damping and MAC stable) filled, the others open; chosen modes as lines."""
    st = ema["stabilisation"]
    order = np.asarray(st["order"])
    freq = np.asarray(st["frequency_hz"])
    zeta = np.asarray(st["damping_ratio"])
    stable = np.asarray(st["stable"], bool)
    fig = go.Figure()
    for mask, name, symbol in ((stable, "stable", "circle"), (~stable, "not stable", "x-thin")):
        fig.add_trace(
            go.Scatter(
                x=freq[mask],
                y=order[mask],
                mode="markers",
                name=name,
                marker={"symbol": symbol, "size": 6},
                hovertext=[
                    f"{f:.3f} Hz, ζ {100 * z:.2f} %, order {o}"
                    for f, z, o in zip(freq[mask], zeta[mask], order[mask], strict=True)
                ],
                hoverinfo="text",
            )
        )
    # the chosen modes' lines and labels in the one layout update (not an add_vline each)
    fig.update_layout(
        shapes=[
            {
                "type": "line",
                "xref": "x",
                "yref": "y domain",
                "x0": m["frequency_hz"],
                "x1": m["frequency_hz"],
                "y0": 0,
                "y1": 1,
                "line": {"dash": "dot", "width": 1},
            }
            for m in ema["modes"]
        ],
        annotations=[
            {
                "text": f"{m['frequency_hz']:.2f} Hz",
                "textangle": -90,
                "showarrow": False,
                "xref": "x",
                "yref": "y domain",
                "x": m["frequency_hz"],
                "y": 1,
                "xanchor": "left",
                "yanchor": "top",
            }
            for m in ema["modes"]
        ],
        title=title,
        xaxis_title="frequency, Hz",
        yaxis_title="model order",
        xaxis={"range": ema["band_hz"]},
    )
    return fig
