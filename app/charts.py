"""Plotly figures (built with the plotly package) from the core's results. SI units on axes."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from app.dynamics import DOF_NAMES, Machine
from app.dynamics.assembly import point_operators

TRANSLATIONS = DOF_NAMES[:3]


def frequencies_figure(modal: dict[str, Any], title: str) -> go.Figure:
    """Natural frequencies of the damped modes (bars) with their damping ratios (markers)."""
    damped = modal["damped_modes"]
    idx = [m["number"] for m in damped]
    hover = [
        f"mode {m['number']}<br>f_n {m['natural_frequency_hz']:.3f} Hz<br>"
        f"f_d {m['damped_frequency_hz']:.3f} Hz<br>"
        f"ζ {m['damping_ratio'] * 100:.2f} %<br>"
        + (
            f"t(1 %) {m['settling_time_s']:.3f} s"
            if m["settling_time_s"] is not None
            else "undamped"
        )
        + f"<br>{m['dominant_dof']} ({m['kind']})"
        for m in damped
    ]
    fig = make_subplots(specs=[[{"secondary_y": True}]])
    fig.add_trace(
        go.Bar(
            x=idx,
            y=[m["natural_frequency_hz"] for m in damped],
            name="natural frequency, Hz",
            hovertext=hover,
            hoverinfo="text",
            marker_color=["#4c78a8" if m["kind"] == "oscillatory" else "#e45756" for m in damped],
        ),
        secondary_y=False,
    )
    fig.add_trace(
        go.Scatter(
            x=idx,
            y=[m["damping_ratio"] * 100 for m in damped],
            name="damping ratio, %",
            mode="markers+lines",
            marker={"size": 9, "color": "#f58518"},
            line={"dash": "dot"},
        ),
        secondary_y=True,
    )
    rigid = modal["rigid_body_modes"]
    fig.update_layout(
        title=f"{title}: natural frequencies ({modal['method']} damped modes; "
        f"{rigid} rigid-body mode{'s' if rigid != 1 else ''} not shown)",
        legend={"orientation": "h", "y": -0.2},
        bargap=0.25,
    )
    fig.update_xaxes(title_text="mode number (as in the modes table)", dtick=1)
    fig.update_yaxes(title_text="natural frequency, Hz", secondary_y=False)
    fig.update_yaxes(title_text="damping ratio, %", secondary_y=True, rangemode="tozero")
    return fig


def _points(machine: Machine) -> tuple[np.ndarray[Any, Any], ...]:
    """Reference positions of element points a and b, and their body indices (−1 ground)."""
    idx = machine.body_index
    pos = np.array([b.position for b in machine.bodies])
    ia = np.array([idx[e.body_a] for e in machine.elements], dtype=int)
    ib = np.array([-1 if e.body_b is None else idx[e.body_b] for e in machine.elements])
    ra = np.array([e.point_a for e in machine.elements]).reshape(-1, 3)
    rb = np.array([e.point_b for e in machine.elements]).reshape(-1, 3)
    pa = pos[ia] + ra if len(ia) else ra
    pb = np.where((ib >= 0)[:, None], pos[np.maximum(ib, 0)] + rb, rb) if len(ib) else rb
    return pos, ia, ib, ra, rb, pa, pb


def mode_figure(
    machine: Machine,
    modal: dict[str, Any],
    index: int,
    scale: float | None = None,
    frames: int = 24,
) -> go.Figure:
    """The machine in 3D — bodies at their centres, elements as lines between their points,
    the floor under the ground points — at rest (grey) and displaced by mode ``index``
    (1-based) times ``scale`` (auto: the largest displacement is 10 % of the machine's
    size), animated over one period in ``frames`` frames (0: a still picture)."""
    mode = modal["modes"][index - 1]
    q = np.asarray(mode["shape"]).reshape(-1, 6)
    pos, ia, ib, ra, rb, pa, pb = _points(machine)
    da = np.einsum("eij,ej->ei", point_operators(ra), q[ia]) if len(ia) else ra * 0
    db = np.einsum("eij,ej->ei", point_operators(rb), q[np.maximum(ib, 0)]) if len(ib) else rb * 0
    db[ib < 0] = 0.0
    all_points = np.vstack([pos, pa, pb])
    size = float(np.max(np.ptp(all_points, axis=0))) or 1.0
    peak = float(np.max(np.abs(np.vstack([q[:, :3], da, db])), initial=0.0))
    if scale is None:
        scale = 0.1 * size / peak if peak > 0 else 1.0
    names = [b.name for b in machine.bodies]
    element_text = [e.name for e in machine.elements for _ in range(3)]
    # each body drawn as a skeleton: lines from its centre to its attachment points
    on_body = ib >= 0
    sk_body = np.concatenate([ia, ib[on_body]]).astype(int)
    sk_local = np.vstack([ra, rb[on_body]])
    sk_d = np.einsum("eij,ej->ei", point_operators(sk_local), q[sk_body])
    sk_centre = pos[sk_body]
    sk_point = sk_centre + sk_local

    def lines(a: np.ndarray[Any, Any], b: np.ndarray[Any, Any]) -> tuple[list[Any], ...]:
        xs: list[Any] = []
        ys: list[Any] = []
        zs: list[Any] = []
        for p, r in zip(a.tolist(), b.tolist(), strict=True):
            xs += [p[0], r[0], None]
            ys += [p[1], r[1], None]
            zs += [p[2], r[2], None]
        return xs, ys, zs

    def columns(p: np.ndarray[Any, Any]) -> tuple[list[float], ...]:
        return p[:, 0].tolist(), p[:, 1].tolist(), p[:, 2].tolist()

    def trace(
        points: tuple[Any, ...], mode: str, name: str, style: dict[str, Any], **kw: Any
    ) -> go.Scatter3d:
        x, y, z = points
        key = "line" if mode == "lines" else "marker"
        return go.Scatter3d(x=x, y=y, z=z, mode=mode, name=name, **{key: style}, **kw)

    def displaced(f: float) -> list[go.Scatter3d]:
        return [
            trace(
                lines(sk_centre + f * scale * q[sk_body, :3], sk_point + f * scale * sk_d),
                "lines",
                "bodies, displaced (centre to attachment points)",
                {"color": "#e45756", "width": 4},
                hoverinfo="skip",
            ),
            trace(
                lines(pa + f * scale * da, pb + f * scale * db),
                "lines",
                "elements, displaced",
                {"color": "#4c78a8", "width": 6},
                text=element_text,
            ),
            trace(
                columns(pos + f * scale * q[:, :3]),
                "markers+text",
                "bodies, displaced",
                {"size": 8, "color": "#e45756"},
                text=names,
            ),
        ]

    grey = "#bbbbbb"
    fig = go.Figure()
    fig.add_trace(
        trace(
            lines(pa, pb),
            "lines",
            "elements at rest",
            {"color": grey, "width": 3},
            hoverinfo="skip",
        )
    )
    fig.add_trace(
        trace(columns(pos), "markers", "bodies at rest", {"size": 5, "color": grey}, text=names)
    )
    fig.add_trace(
        trace(
            lines(sk_centre, sk_point),
            "lines",
            "bodies at rest (skeleton)",
            {"color": grey, "width": 2},
            hoverinfo="skip",
        )
    )
    for t in displaced(1.0):
        fig.add_trace(t)
    ground = pb[ib < 0] if len(ib) else np.zeros((0, 3))
    if len(ground):
        lo, hi = all_points.min(axis=0) - 0.1 * size, all_points.max(axis=0) + 0.1 * size
        z0 = float(ground[:, 2].min())
        fig.add_trace(
            go.Mesh3d(
                x=[lo[0], hi[0], hi[0], lo[0]],
                y=[lo[1], lo[1], hi[1], hi[1]],
                z=[z0] * 4,
                i=[0, 0],
                j=[1, 2],
                k=[2, 3],
                name="floor",
                color="#d8cfc0",
                opacity=0.5,
                hoverinfo="skip",
                showlegend=True,
            )
        )
    freq = mode["frequency_hz"]
    kind = "rigid-body mode" if mode["rigid_body"] else f"{freq:.3f} Hz"
    fig.update_layout(
        title=f"{machine.name}: mode {index} ({kind}), dominant {mode['dominant_dof']}, "
        f"displacement × {scale:.3g}",
        scene={
            "xaxis": {"title": {"text": "x, m"}},
            "yaxis": {"title": {"text": "y, m"}},
            "zaxis": {"title": {"text": "z, m"}},
            "aspectmode": "data",
        },
        legend={"orientation": "h"},
        uirevision="mode",
    )
    if frames > 0:
        phases = np.linspace(0.0, 2 * np.pi, frames, endpoint=False)
        fig.frames = [
            go.Frame(name=str(k), data=displaced(float(np.cos(ph))), traces=[3, 4, 5])
            for k, ph in enumerate(phases)
        ]
        play = {
            "frame": {"duration": 60, "redraw": True},
            "fromcurrent": True,
            "mode": "immediate",
            "transition": {"duration": 0},
        }
        fig.update_layout(
            updatemenus=[
                {
                    "type": "buttons",
                    "showactive": False,
                    "x": 0.0,
                    "yanchor": "top",
                    "direction": "right",
                    "y": 1.0,
                    "xanchor": "left",
                    "buttons": [
                        {"label": "▶ play", "method": "animate", "args": [None, play]},
                        {
                            "label": "❚❚ pause",
                            "method": "animate",
                            "args": [[None], {"mode": "immediate", "frame": {"duration": 0}}],
                        },
                    ],
                }
            ]
        )
    return fig


def energy_figure(modal: dict[str, Any], index: int, title: str) -> go.Figure:
    """Kinetic-energy share of mode ``index`` (1-based) by body, %."""
    mode = modal["modes"][index - 1]
    shares = mode["energy_by_body"]
    fig = go.Figure(
        go.Bar(
            x=list(shares),
            y=[100 * v for v in shares.values()],
            marker_color="#4c78a8",
            name="kinetic energy share",
        )
    )
    fig.update_layout(title=f"{title}: mode {index}, kinetic energy by body")
    fig.update_xaxes(title_text="body")
    fig.update_yaxes(title_text="kinetic energy share, %", range=[0, 100])
    return fig


def compare_figure(cmp: dict[str, Any], title: str) -> go.Figure:
    """Natural-frequency shift of each MAC-paired mode from ``a`` to ``b``, %."""
    pairs = cmp["pairs"]
    pct = [p["shift_percent"] for p in pairs]
    fig = go.Figure(
        go.Bar(
            x=[f"{p['mode_a']}→{p['mode_b']}" for p in pairs],
            y=pct,
            name="frequency shift, %",
            text=[f"{p['shift_hz']:+.3f} Hz, MAC {p['mac']:.3f}" for p in pairs],
            marker_color=["#e45756" if v < 0 else "#54a24b" for v in pct],
        )
    )
    fig.update_layout(
        title=f"{title}: '{cmp['b']['label']}' against '{cmp['a']['label']}', modes paired by MAC"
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


def trend_figure(trend: dict[str, Any], title: str, max_modes: int = 8) -> go.Figure:
    """Tracked modes' natural frequency (top) and damping ratio (bottom) against taken_at;
    the baseline as dashed lines."""
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.08)
    snaps = [s for s in trend["snapshots"] if s["modes"]]
    dates = [s["taken_at"] for s in snaps]
    for b in trend["baseline"]["modes"][:max_modes]:
        freq, zeta = [], []
        for s in snaps:
            m = next((x for x in s["modes"] if x["baseline_mode"] == b["mode"]), None)
            freq.append(m["frequency_hz"] if m else None)
            zeta.append(100 * m["damping_ratio"] if m and m["damping_ratio"] is not None else None)
        name = f"mode {b['mode']} ({b['dominant_dof']})"
        fig.add_trace(
            go.Scatter(x=dates, y=freq, mode="lines+markers", name=name, legendgroup=name),
            row=1,
            col=1,
        )
        fig.add_trace(
            go.Scatter(
                x=dates, y=zeta, mode="lines+markers", name=name, legendgroup=name, showlegend=False
            ),
            row=2,
            col=1,
        )
        if dates:
            fig.add_trace(
                go.Scatter(
                    x=[dates[0], dates[-1]],
                    y=[b["frequency_hz"]] * 2,
                    mode="lines",
                    line={"dash": "dash", "width": 1},
                    name=f"{name} baseline",
                    legendgroup=name,
                    showlegend=False,
                    hoverinfo="skip",
                ),
                row=1,
                col=1,
            )
    fig.update_layout(title=f"{title}: trend over condition snapshots (baseline dashed)")
    fig.update_yaxes(title_text="natural frequency, Hz", type="log", row=1, col=1)
    fig.update_yaxes(title_text="damping ratio, %", row=2, col=1)
    fig.update_xaxes(title_text="taken at (UTC)", row=2, col=1)
    return fig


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


def default_dofs(response: dict[str, Any], count: int = 6) -> list[str]:
    """The DOF with the largest peak amplitudes, translations and rotations alike."""
    peaks = {k: max((abs(v) for v in vals), default=0.0) for k, vals in response["q"].items()}
    moving = [k for k in response["dof_labels"] if peaks[k] > 0]
    trans = sorted(
        (k for k in moving if k.rsplit(".", 1)[1] in TRANSLATIONS), key=peaks.__getitem__
    )
    rots = sorted(
        (k for k in moving if k.rsplit(".", 1)[1] not in TRANSLATIONS), key=peaks.__getitem__
    )
    half = count // 2
    picked = trans[::-1][:half] + rots[::-1][: count - min(half, len(trans))]
    return [k for k in response["dof_labels"] if k in picked]


def response_figure(
    response: dict[str, Any],
    dofs: Sequence[str] | None,
    title: str,
    quantity: str = "q",
    envelope: float | None = None,
) -> go.Figure:
    """Time histories: translations (m or m/s) on top, rotations (rad or rad/s) below. With
    ``envelope`` (a decay rate α, 1/s) each curve gets its ±peak·e^(−αt) envelope."""
    chosen = list(dofs) if dofs else default_dofs(response)
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.08)
    t = response["t"]
    decay = np.exp(-envelope * np.asarray(t)) if envelope is not None else None
    for label in chosen:
        row = 1 if label.rsplit(".", 1)[1] in TRANSLATIONS else 2
        values = response[quantity][label]
        fig.add_trace(go.Scatter(x=t, y=values, name=label, mode="lines"), row=row, col=1)
        if decay is not None:
            peak = max((abs(v) for v in values), default=0.0)
            env = (peak * decay).tolist()
            style = {"dash": "dot", "width": 1, "color": "#888888"}
            fig.add_trace(
                go.Scatter(
                    x=t + t[::-1],
                    y=env + [-v for v in env[::-1]],
                    name=f"{label} envelope",
                    mode="lines",
                    line=style,
                    legendgroup="envelope",
                    showlegend=False,
                    hoverinfo="skip",
                ),
                row=row,
                col=1,
            )
    vel = quantity == "v"
    fig.update_yaxes(title_text="velocity, m/s" if vel else "displacement, m", row=1, col=1)
    fig.update_yaxes(title_text="angular velocity, rad/s" if vel else "rotation, rad", row=2, col=1)
    fig.update_xaxes(title_text="time, s", row=2, col=1)
    note = f", envelope of the dominant mode (α = {envelope:.3g} 1/s)" if envelope else ""
    fig.update_layout(title=f"{title}: free damped response{note}", legend={"orientation": "h"})
    return fig


def snapshots_figure(snapshots: Sequence[Any], title: str) -> go.Figure:
    """Natural frequency of each damped mode across condition snapshots (by taken_at)."""
    fig = go.Figure()
    numbers = sorted({d["number"] for s in snapshots for d in s.results["damped_modes"]})
    for number in numbers:
        xs, ys, texts = [], [], []
        for s in snapshots:
            for d in s.results["damped_modes"]:
                if d["number"] == number:
                    xs.append(s.taken_at.isoformat())
                    ys.append(d["natural_frequency_hz"])
                    texts.append(f"{s.label}: mode {number}, ζ {d['damping_ratio'] * 100:.2f} %")
        fig.add_trace(
            go.Scatter(x=xs, y=ys, text=texts, mode="lines+markers", name=f"mode {number}")
        )
    fig.update_layout(title=f"{title}: natural frequencies across condition snapshots")
    fig.update_xaxes(title_text="taken at (UTC)")
    fig.update_yaxes(title_text="natural frequency, Hz", type="log")
    return fig


def bode_figure(frf: dict[str, Any], title: str) -> go.Figure:
    """FRF magnitude (log) and phase against frequency, natural frequencies marked."""
    fig = make_subplots(
        rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.08, row_heights=[0.65, 0.35]
    )
    f = frf["frequency_hz"]
    for out in frf["outputs"]:
        fig.add_trace(
            go.Scatter(
                x=f, y=out["magnitude"], name=out["label"], mode="lines", legendgroup=out["label"]
            ),
            row=1,
            col=1,
        )
        fig.add_trace(
            go.Scatter(
                x=f,
                y=out["phase_deg"],
                name=out["label"],
                mode="lines",
                legendgroup=out["label"],
                showlegend=False,
            ),
            row=2,
            col=1,
        )
    for fn in frf["natural_frequencies_hz"]:
        fig.add_vline(x=fn, line={"dash": "dot", "width": 1, "color": "#999999"})
    fig.update_xaxes(type="log", title_text="frequency, Hz", row=2, col=1)
    fig.update_xaxes(type="log", row=1, col=1)
    fig.update_yaxes(type="log", title_text=f"{frf['kind']}, {frf['unit']}", row=1, col=1)
    fig.update_yaxes(title_text="phase, °", row=2, col=1, range=[-180, 180], dtick=90)
    fig.update_layout(title=f"{title}: FRF ({frf['kind']}); natural frequencies dotted")
    return fig


def unbalance_figure(unb: dict[str, Any], zones: dict[str, Any], title: str) -> go.Figure:
    """Velocity RMS (mm/s, worst direction) at each point against drive speed, severity
    limits, resonance zones shaded and the nominal speed marked."""
    fig = go.Figure()
    rpm = unb["speed_rpm"]
    for p in unb["points"]:
        fig.add_trace(
            go.Scatter(
                x=rpm,
                y=p["velocity_rms_max_mm_s"],
                mode="lines",
                name=f"{p['label']} ({p['nominal_zone']} at nominal)",
            )
        )
    for z in zones["zones"]:
        lo, hi = z["drive_rpm"]
        fig.add_vrect(
            x0=lo,
            x1=max(hi, lo + 1e-6 * max(rpm[-1], 1.0)),
            fillcolor="#e45756",
            opacity=0.15,
            line_width=0,
        )
    for name, v in unb["zone_limits_mm_s"].items():
        fig.add_hline(
            y=v,
            line={"dash": "dash", "width": 1, "color": "#777777"},
            annotation_text=f"zone {name} {v} mm/s",
            annotation_position="top left",
        )
    fig.add_vline(
        x=unb["nominal_rpm"],
        line={"color": "#222222", "width": 2},
        annotation_text=f"nominal {unb['nominal_rpm']:.0f} rpm ("
        + ", ".join(f"{body} {rpm:.0f} rpm" for body, rpm in unb["nominal_rotor_rpm"].items())
        + ")",
    )
    fig.update_layout(
        title=f"{title}: unbalance response ({unb['standard']}); resonance zones shaded"
    )
    fig.update_xaxes(title_text="drive speed, rpm")
    fig.update_yaxes(title_text="velocity RMS, mm/s", type="log")
    return fig


def campbell_figure(c: dict[str, Any], title: str) -> go.Figure:
    """Natural frequencies |p|/2π against drive speed, one line per tracked mode (forward
    whirl solid, backward dotted), order lines dashed and critical speeds marked."""
    fig = go.Figure()
    rpm = c["speed_rpm"]
    for m in c["modes"]:
        whirl = next((w for w in m["whirl"][1:] if w), "")
        dash = "dot" if whirl == "backward" else "solid"
        fig.add_trace(
            go.Scatter(
                x=m["speed_rpm"],
                y=m["frequency_hz"],
                mode="lines",
                line={"dash": dash, "width": 1.5},
                name=f"mode {m['number']}" + (f" ({whirl})" if whirl else ""),
            )
        )
    for line in c["order_lines"]:
        fig.add_trace(
            go.Scatter(
                x=rpm,
                y=line["frequency_hz"],
                mode="lines",
                line={"dash": "dash", "color": "#444444", "width": 1},
                name=f"{line['order']:g}× {line['rotor']}",
            )
        )
    cs = c["critical_speeds"]
    if cs:
        fig.add_trace(
            go.Scatter(
                x=[x["drive_rpm"] for x in cs],
                y=[x["frequency_hz"] for x in cs],
                mode="markers",
                marker={"size": 8, "symbol": "x", "color": "#e45756"},
                name="critical speeds",
                text=[f"{x['order']:g}× {x['rotor']}, mode {x['number']}" for x in cs],
            )
        )
    fig.update_layout(title=f"{title}: Campbell diagram (gyroscopic coupling included)")
    fig.update_xaxes(title_text="drive speed, rpm")
    fig.update_yaxes(title_text="natural frequency, Hz")
    return fig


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
    for m in ema["modes"]:
        fig.add_vline(
            x=m["frequency_hz"],
            line={"dash": "dot", "width": 1},
            annotation_text=f"{m['frequency_hz']:.2f} Hz",
            annotation_textangle=-90,
        )
    fig.update_layout(
        title=title,
        xaxis_title="frequency, Hz",
        yaxis_title="model order",
        xaxis={"range": ema["band_hz"]},
    )
    return fig
