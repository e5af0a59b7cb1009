"""Plotly figure of the Campbell diagram (:class:`~app.dynamics.campbell.CampbellResult`):
natural frequencies (Hz) against drive speed (rpm)."""

from __future__ import annotations

import plotly.graph_objects as go

from app.dynamics.campbell import CampbellResult


def campbell_figure(c: CampbellResult, title: str) -> go.Figure:
    """Natural frequencies |p|/2π against drive speed, one line per tracked mode (forward
    whirl solid, backward dotted), order lines dashed and critical speeds marked."""
    traces: list[go.Scatter] = []
    rpm = c.speed_rpm
    for m in sorted(c.modes, key=lambda m: (m.body, m.number)):
        whirl = next((w for w in m.whirl[1:] if w), "")
        dash = "dot" if whirl == "backward" else "solid"
        traces.append(
            go.Scatter(
                x=m.speed_rpm,
                y=m.frequency_hz,
                mode="lines",
                line={"dash": dash, "width": 1.5},
                name=f"mode {m.number}" + (f" ({whirl})" if whirl else ""),
                # the legend grouped by the body that moves most in the mode
                legendgroup=f"body {m.body}",
                legendgrouptitle={"text": f"{m.body} modes"},
            )
        )
    for line in c.order_lines:
        traces.append(
            go.Scatter(
                x=rpm,
                y=line.frequency_hz,
                mode="lines",
                line={"dash": "dash", "color": "#444444", "width": 1},
                name=f"{line.order:g}× {line.rotor}",
                legendgroup="orders",
                legendgrouptitle={"text": "excitation orders"},
            )
        )
    cs = c.critical_speeds
    if cs:
        traces.append(
            go.Scatter(
                x=[x.drive_rpm for x in cs],
                y=[x.frequency_hz for x in cs],
                mode="markers",
                marker={"size": 8, "symbol": "x", "color": "#e45756"},
                name="critical speeds",
                legendgroup="critical",
                legendgrouptitle={"text": "critical speeds"},
                text=[f"{x.order:g}× {x.rotor}, mode {x.number}" for x in cs],
            )
        )
    fig = go.Figure(data=traces)  # one validation for all traces, not one per add_trace
    fig.update_layout(title=f"{title}: Campbell diagram (gyroscopic coupling included)")
    fig.update_xaxes(title_text="drive speed, rpm", range=[0, max(rpm)])
    fig.update_yaxes(title_text="natural frequency, Hz", range=[0, frequency_top(c)])
    return fig


#: Headroom above the highest order line's frequency at the highest speed.
HEADROOM = 1.15


def frequency_top(c: CampbellResult) -> float:
    """The frequency axis's top (Hz): the excitation orders' band up to the highest speed,
    with 15 % headroom (the modes that can be met there, and every critical speed), not
    the highest mode, which may lie far above anything the machine excites; with no
    order line, the highest mode."""
    reach = [max(line.frequency_hz) for line in c.order_lines if line.frequency_hz]
    if not reach:
        return HEADROOM * max((max(m.frequency_hz) for m in c.modes), default=1.0)
    return HEADROOM * max(reach)
