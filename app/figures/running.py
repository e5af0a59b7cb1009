"""Plotly figures of running vibration: the velocity spectrum with the rotor orders marked,
and a waterfall of a channel's spectra over a machine's snapshots (mm/s against Hz)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from datetime import datetime
from typing import Any

import plotly.graph_objects as go

SQRT2 = math.sqrt(2.0)
#: The most dates the waterfall's snapshot axis labels.
WATERFALL_TICKS = 8


def spectrum_figure(result: dict[str, Any], channel: str, title: str) -> go.Figure:
    """RMS velocity per line (mm/s) against frequency (Hz) at one channel, each rotor order
    marked by a dashed line at its frequency with its measured amplitude as an RMS (the
    peak amplitude / √2: the axis's convention; a windowed tone spreads over a few lines,
    so the lines' own heights stay below it)."""
    spec = result["spectrum"]
    ch = next(c for c in result["channels"] if c["channel"] == channel)
    fig = go.Figure(
        go.Scatter(
            x=spec["frequency_hz"],
            y=spec["velocity_rms_mm_s"][channel],
            mode="lines",
            name=f"{channel}: {ch['velocity_rms_mm_s']:.2f} mm/s RMS (zone {ch['zone']})",
        )
    )
    shapes, notes = [], []
    for p in ch["peaks"]:
        shapes.append(
            {
                "type": "line",
                "xref": "x",
                "yref": "paper",
                "x0": p["frequency_hz"],
                "x1": p["frequency_hz"],
                "y0": 0,
                "y1": 1,
                "line": {"dash": "dot", "width": 1, "color": "#e45756"},
            }
        )
        notes.append(
            {
                "x": p["frequency_hz"],
                "y": 1,
                "xref": "x",
                "yref": "paper",
                "yanchor": "bottom",
                "showarrow": False,
                "textangle": -90,
                "text": f"{p['order']:g}× {p['rotor']} {p['velocity_mm_s'] / SQRT2:.2f} mm/s RMS",
                "font": {"size": 10},
            }
        )
    lo, hi = result["band_hz"]
    fig.update_layout(  # one layout update for every marker
        title=f"{title}: velocity spectrum at {channel}, drive "
        + (
            f"{result['speed_rpm']:.1f} rpm" if result["speed_rpm"] is not None else "speed unknown"
        ),
        shapes=shapes,
        annotations=notes,
        xaxis={"title": {"text": "frequency, Hz"}, "range": [0, hi]},
        yaxis={"title": {"text": f"velocity RMS per line, mm/s (band {lo:g}–{hi:g} Hz)"}},
        margin={"t": 140},
    )
    return fig


def waterfall_figure(
    history: Sequence[tuple[datetime, str, dict[str, Any]]], channel: str, title: str
) -> go.Figure:
    """One spectrum line per snapshot (x frequency Hz, y snapshot date, z mm/s), oldest at
    the front; ``history`` holds (taken_at, label, result) with the channel measured."""
    fig = go.Figure()
    for k, (when, label, result) in enumerate(history):
        spec = result["spectrum"]
        fig.add_trace(
            go.Scatter3d(
                x=spec["frequency_hz"],
                y=[k] * len(spec["frequency_hz"]),
                z=spec["velocity_rms_mm_s"][channel],
                mode="lines",
                name=f"{when:%Y-%m-%d} {label}",
            )
        )
    # at most WATERFALL_TICKS dates on the snapshot axis, evenly spaced: one a snapshot
    # would overlap once there are more than a few
    ticks = list(range(0, len(history), math.ceil(len(history) / WATERFALL_TICKS) or 1))
    fig.update_layout(
        title=f"{title}: waterfall of {channel} over {len(history)} snapshot(s)",
        scene={
            "xaxis": {"title": {"text": "frequency, Hz"}},
            "yaxis": {
                "title": {"text": "snapshot taken at (date)"},
                "tickvals": ticks,
                "ticktext": [f"{history[k][0]:%Y-%m-%d}" for k in ticks],
            },
            "zaxis": {"title": {"text": "velocity RMS per line, mm/s"}},
        },
    )
    return fig
