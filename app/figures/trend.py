"""Plotly figures of a machine's condition over time: each damped mode's natural frequency
across its snapshots, and the trend of the tracked modes' frequency shift (%) and damping
(%) from the baseline."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import plotly.colors as plotly_colors
import plotly.graph_objects as go
from plotly.subplots import make_subplots


def snapshots_figure(snapshots: Sequence[Any], title: str) -> go.Figure:
    """Natural frequency of each damped mode across condition snapshots (by taken_at)."""
    traces: list[go.Scatter] = []

    # each damped mode by its mode number (a snapshot stored before numbers: its position)
    def number(j: int, d: dict[str, Any]) -> int:
        return int(d.get("number") or j + 1)

    numbers = sorted(
        {number(j, d) for s in snapshots for j, d in enumerate(s.results["damped_modes"])}
    )
    for n in numbers:
        xs, ys, texts = [], [], []
        for s in snapshots:
            for j, d in enumerate(s.results["damped_modes"]):
                if number(j, d) == n:
                    xs.append(s.taken_at.isoformat())
                    ys.append(d["natural_frequency_hz"])
                    texts.append(f"{s.label}: mode {n}, ζ {d['damping_ratio'] * 100:.2f} %")
        traces.append(go.Scatter(x=xs, y=ys, text=texts, mode="lines+markers", name=f"mode {n}"))
    fig = go.Figure(data=traces)
    fig.update_layout(title=f"{title}: natural frequencies across condition snapshots")
    fig.update_xaxes(title_text="taken at (UTC)")
    fig.update_yaxes(title_text="natural frequency, Hz", type="log")
    return fig


#: The trend's limit lines: a natural frequency more than this far from the baseline, %,
#: calls for a look (an isolator at 80 % of its stiffness shifts its modes by about 10 %).
TREND_LIMIT_PERCENT = 5.0


#: Above this many snapshots the trend draws lines without markers.
TREND_MARKERS_MAX = 60


#: Marker symbols, cycled with the colours, so lines that overlap stay told apart.
SYMBOLS = ("circle", "square", "diamond", "triangle-up", "x", "cross", "star", "hexagon")


def changed_most(trend: dict[str, Any]) -> list[int]:
    """The baseline modes' numbers, the one whose natural frequency moved furthest from
    the baseline (largest |shift|, %, over the snapshots) first; ties by mode number."""
    furthest: dict[int, float] = {b["mode"]: 0.0 for b in trend["baseline"]["modes"]}
    for s in trend["snapshots"]:
        for m in s["modes"]:
            if m["baseline_mode"] in furthest and m["shift_percent"] is not None:
                furthest[m["baseline_mode"]] = max(
                    furthest[m["baseline_mode"]], abs(m["shift_percent"])
                )
    return sorted(furthest, key=lambda n: (-furthest[n], n))


def trend_figure(
    trend: dict[str, Any],
    title: str,
    shown_modes: int = 8,
    limit_percent: float = TREND_LIMIT_PERCENT,
) -> go.Figure:
    """Tracked modes' natural-frequency shift from the baseline, % (top, with the limit
    lines at ± ``limit_percent``) and damping ratio, % (bottom, the baseline's dashed)
    against taken_at. Every baseline mode has its legend entry, the ones that changed
    most first; the ``shown_modes`` of them that changed most are drawn, the others one
    click on the legend away. The date axis keeps a bounded number of ticks, so 200
    snapshots stay readable."""
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.08)
    snaps = [s for s in trend["snapshots"] if s["modes"]]
    style = "lines+markers" if len(snaps) <= TREND_MARKERS_MAX else "lines"
    palette = plotly_colors.qualitative.Plotly
    by_number = {b["mode"]: b for b in trend["baseline"]["modes"]}
    for k, number in enumerate(changed_most(trend)):
        look = {"color": palette[k % len(palette)], "symbol": SYMBOLS[k % len(SYMBOLS)]}
        _add_mode(fig, by_number[number], snaps, style, look, k < shown_modes)
    for sign in (1, -1):
        fig.add_hline(
            y=sign * limit_percent,
            line={"color": "#b00020", "dash": "dash", "width": 1.5},
            annotation_text=f"limit {sign * limit_percent:+g} %",
            annotation_position="top left" if sign > 0 else "bottom left",
            row=1,
            col=1,
        )
    fig.add_hline(y=0, line={"color": "#888888", "width": 1}, row=1, col=1)
    fig.update_layout(
        title=f"{title}: trend over condition snapshots (limits ± {limit_percent:g} %, "
        "baseline damping dashed)",
        legend={"orientation": "h", "y": -0.15, "yanchor": "top"},
        margin={"b": 120},
    )
    fig.update_yaxes(
        title_text="natural frequency shift from baseline, %", automargin=True, row=1, col=1
    )
    fig.update_yaxes(title_text="damping ratio, %", automargin=True, row=2, col=1)
    fig.update_xaxes(nticks=8, automargin=True, tickangle=0)
    fig.update_xaxes(title_text="taken at (UTC)", row=2, col=1)
    return fig


def _add_mode(
    fig: go.Figure,
    b: dict[str, Any],
    snaps: list[dict[str, Any]],
    style: str,
    look: dict[str, str],
    shown: bool,
) -> None:
    """Baseline mode ``b`` over the snapshots: its shift (%, top), its damping ratio (%,
    bottom) and the baseline's damping ratio dashed; None where a snapshot lacks it. In
    the colour and marker symbol of ``look``; drawn unless ``shown`` is false (then in
    the legend only)."""
    colour = {"color": look["color"]}
    marker = colour | {"symbol": look["symbol"], "size": 7}
    visible: bool | str = True if shown else "legendonly"
    dates = [s["taken_at"] for s in snaps]
    shift, zeta, freq = [], [], []
    for s in snaps:
        m = next((x for x in s["modes"] if x["baseline_mode"] == b["mode"]), None)
        shift.append(m["shift_percent"] if m else None)
        freq.append(m["frequency_hz"] if m else None)
        zeta.append(100 * m["damping_ratio"] if m and m["damping_ratio"] is not None else None)
    name = f"mode {b['mode']} ({b['dominant_dof']}, {b['frequency_hz']:.3g} Hz)"
    fig.add_trace(
        go.Scatter(
            x=dates,
            y=shift,
            customdata=freq,
            mode=style,
            name=name,
            legendgroup=name,
            line=colour,
            marker=marker,
            visible=visible,
            hovertemplate="%{x}<br>%{y:+.2f} % (%{customdata:.3f} Hz)",
        ),
        row=1,
        col=1,
    )
    fig.add_trace(
        go.Scatter(
            x=dates,
            y=zeta,
            mode=style,
            name=name,
            legendgroup=name,
            showlegend=False,
            line=colour,
            marker=marker,
            visible=visible,
        ),
        row=2,
        col=1,
    )
    if dates and b["damping_ratio"] is not None:
        fig.add_trace(
            go.Scatter(
                x=[dates[0], dates[-1]],
                y=[100 * b["damping_ratio"]] * 2,
                mode="lines",
                line={"dash": "dash", "width": 1} | colour,
                name=f"{name} baseline",
                legendgroup=name,
                showlegend=False,
                visible=visible,
                hoverinfo="skip",
            ),
            row=2,
            col=1,
        )
