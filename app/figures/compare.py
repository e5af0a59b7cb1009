"""Plotly figures of the comparison of two condition snapshots (``compare`` of the condition
service: the MAC-paired modes' frequency shifts and the MAC matrix)."""

from __future__ import annotations

from typing import Any

import plotly.graph_objects as go


def compare_figure(cmp: dict[str, Any], title: str) -> go.Figure:
    """Natural-frequency shift of each MAC-paired mode from ``a`` to ``b``, %."""
    pairs = cmp["pairs"]
    pct = [p["shift_percent"] for p in pairs]
    weak = [bool(p.get("uncertain")) for p in pairs]
    fig = go.Figure(
        go.Bar(
            x=[f"{p['mode_a']}→{p['mode_b']}" for p in pairs],
            y=pct,
            name="frequency shift, %",
            text=[
                f"{p['shift_hz']:+.3f} Hz, MAC {p['mac']:.3f}" + (" (uncertain)" if w else "")
                for p, w in zip(pairs, weak, strict=True)
            ],
            marker={
                "color": [
                    "#aaaaaa" if w else "#e45756" if v < 0 else "#54a24b"
                    for v, w in zip(pct, weak, strict=True)
                ],
                "pattern": {"shape": ["/" if w else "" for w in weak]},
            },
            customdata=["uncertain" if w else "sure" for w in weak],
        )
    )
    note = (
        f"; hatched grey: uncertain pairing (MAC < {cmp.get('uncertain_below', 0.8):g})"
        if any(weak)
        else ""
    )
    fig.update_layout(
        title=f"{title}: '{cmp['b']['label']}' against '{cmp['a']['label']}', "
        f"modes paired by MAC{note}"
    )
    fig.update_xaxes(title_text="mode (a → b)", type="category")
    fig.update_yaxes(title_text="frequency shift, %")
    return fig


def mac_figure(cmp: dict[str, Any], title: str) -> go.Figure:
    """The MAC matrix between the elastic modes of ``a`` (rows) and ``b`` (columns)."""
    fig = go.Figure(
        go.Heatmap(
            z=cmp["mac"],
            x=[str(m) for m in cmp["modes_b"]],
            y=[str(m) for m in cmp["modes_a"]],
            zmin=0,
            zmax=1,
            colorscale="Blues",
            colorbar={"title": {"text": "MAC"}},
        )
    )
    fig.update_layout(title=f"{title}: MAC, '{cmp['a']['label']}' × '{cmp['b']['label']}'")
    fig.update_xaxes(title_text=f"mode of '{cmp['b']['label']}'", type="category")
    fig.update_yaxes(
        title_text=f"mode of '{cmp['a']['label']}'", type="category", autorange="reversed"
    )
    return fig
