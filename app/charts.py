"""Plotly figures (built with the plotly package) from the core's results. SI units on axes."""

from __future__ import annotations

import copy
import functools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import orjson
import plotly.colors as plotly_colors
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from app.dynamics import DOF_NAMES, Machine
from app.dynamics.assembly import point_operators
from app.dynamics.shape import (
    BOX_EDGES,
    BOX_TRIANGLES,
    auto_scale,
    box_corners,
    equivalent_box,
    move_rigidly,
)

TRANSLATIONS = DOF_NAMES[:3]


def figure_json(fig: go.Figure) -> str:
    """The figure's JSON text, ``{"data", "layout", "frames"?}``, arrays as number lists.
    The figures hold numpy arrays (plotly validates a list item by item, 0.2 s for an FRF of
    2000 points, an array at once); ``fig.to_json`` would write them as base64 typed arrays,
    so each trace, frame and the layout go to orjson as they are (several times faster
    than plotly's encoder)."""
    doc: dict[str, Any] = {
        "data": [trace.to_plotly_json() for trace in fig.data],
        "layout": fig.layout.to_plotly_json(),
    }
    if fig.frames:
        doc["frames"] = [frame.to_plotly_json() for frame in fig.frames]
    return orjson.dumps(doc, option=orjson.OPT_SERIALIZE_NUMPY).decode()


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
    """The machine in 3D — each body as its equivalent uniform box (from its mass and
    inertia), elements as lines between their points, the floor under the ground points —
    at rest (grey, translucent) and moved by mode ``index`` (1-based) times ``scale``
    (auto: the largest displacement of any drawn point is AUTO_FRACTION of the machine's
    size), animated over one period in ``frames`` frames (0: a still picture). The page
    loops the frames; the figure carries no controls of its own."""
    mode = modal["modes"][index - 1]
    q = np.asarray(mode["shape"]).reshape(-1, 6)
    pos, ia, ib, ra, rb, pa, pb = _points(machine)
    corners = []  # per body, relative to its centre (body frame = reference axes)
    for b in machine.bodies:
        half, axes = equivalent_box(b.mass, b.inertia)
        corners.append(box_corners(half, axes))
    n = len(machine.bodies)
    rel = np.vstack(corners) if n else np.zeros((0, 3))
    owner = np.repeat(np.arange(n), 8)
    rest_corners = pos[owner] + rel
    # first-order displacements of every drawn point, for the size and the auto scale
    d_corner = np.einsum("eij,ej->ei", point_operators(rel), q[owner]) if n else rel
    da = np.einsum("eij,ej->ei", point_operators(ra), q[ia]) if len(ia) else ra * 0
    db = np.einsum("eij,ej->ei", point_operators(rb), q[np.maximum(ib, 0)]) if len(ib) else rb * 0
    db[ib < 0] = 0.0
    all_points = np.vstack([pos, pa, pb, rest_corners])
    size = float(np.max(np.ptp(all_points, axis=0))) or 1.0
    peak = float(np.max(np.linalg.norm(np.vstack([q[:, :3], da, db, d_corner]), axis=1), initial=0))
    if scale is None:
        scale = auto_scale(size, peak, float(np.abs(q[:, 3:]).max(initial=0.0)))
    names = [b.name for b in machine.bodies]
    element_text = [e.name for e in machine.elements for _ in range(3)]
    palette = ["#e45756", "#4c78a8", "#54a24b", "#f58518", "#b279a2", "#72b7b2", "#9d755d"]
    tri = (BOX_TRIANGLES[None, :, :] + 8 * np.arange(n)[:, None, None]).reshape(-1, 3)
    face_colour = [palette[k % len(palette)] for k in range(n) for _ in range(12)]
    top = np.array([c[:, 2].max() for c in corners]) if n else np.zeros(0)
    edge_a = (BOX_EDGES[None, :, 0] + 8 * np.arange(n)[:, None]).ravel()
    edge_b = (BOX_EDGES[None, :, 1] + 8 * np.arange(n)[:, None]).ravel()
    # measurement points (the analyser's nodes), moving with their bodies
    mp = machine.measurement_points
    mp_body = np.array([machine.body_index[p.body] for p in mp], int)
    mp_local = np.array([p.point for p in mp], float).reshape(-1, 3)
    mp_d = np.einsum("eij,ej->ei", point_operators(mp_local), q[mp_body]) if mp else mp_local
    mp_at = pos[mp_body] + mp_local if mp else mp_local
    mp_text = [f"{p.node}" + (f" {p.label}" if p.label else "") for p in mp]

    def lines(a: np.ndarray[Any, Any], b: np.ndarray[Any, Any]) -> tuple[list[Any], ...]:
        xs: list[Any] = []
        ys: list[Any] = []
        zs: list[Any] = []
        for p, r in zip(a.tolist(), b.tolist(), strict=True):
            xs += [p[0], r[0], None]
            ys += [p[1], r[1], None]
            zs += [p[2], r[2], None]
        return xs, ys, zs

    def boxes(points: np.ndarray[Any, Any], **style: Any) -> go.Mesh3d:
        return go.Mesh3d(
            x=points[:, 0].tolist(),
            y=points[:, 1].tolist(),
            z=points[:, 2].tolist(),
            i=tri[:, 0].tolist(),
            j=tri[:, 1].tolist(),
            k=tri[:, 2].tolist(),
            text=[names[k] for k in owner],
            hoverinfo="text",
            flatshading=True,
            showlegend=True,
            **style,
        )

    def point_trace(f: float) -> list[go.Scatter3d]:
        if not mp:
            return []
        at = mp_at + f * scale * mp_d
        return [
            go.Scatter3d(
                x=at[:, 0].tolist(),
                y=at[:, 1].tolist(),
                z=at[:, 2].tolist(),
                mode="markers+text",
                name="measurement points (node)",
                marker={"size": 4, "color": "#54a24b", "symbol": "diamond"},
                text=mp_text,
            )
        ]

    def displaced(f: float) -> list[go.Scatter3d | go.Mesh3d]:
        moved = [move_rigidly(c, pos[k], q[k], f * scale) for k, c in enumerate(corners)]
        centres = pos + f * scale * q[:, :3]
        ex, ey, ez = lines(pa + f * scale * da, pb + f * scale * db)
        flat = np.vstack(moved) if n else np.zeros((0, 3))
        bx, by, bz = lines(flat[edge_a], flat[edge_b])
        return [
            boxes(flat, name="bodies, displaced", facecolor=face_colour, opacity=0.45),
            go.Scatter3d(
                x=bx,
                y=by,
                z=bz,
                mode="lines",
                name="body edges",
                line={"color": "#555555", "width": 2},
                hoverinfo="skip",
                showlegend=False,
            ),
            go.Scatter3d(
                x=ex,
                y=ey,
                z=ez,
                mode="lines",
                name="elements, displaced",
                line={"color": "#333333", "width": 5},
                text=element_text,
            ),
            # labels above each box, so close bodies' names do not overlap their solids
            go.Scatter3d(
                x=centres[:, 0].tolist(),
                y=centres[:, 1].tolist(),
                z=(centres[:, 2] + top + 0.04 * size).tolist(),
                mode="text",
                text=names,
                textposition="top center",
                name="body names",
                hoverinfo="skip",
                showlegend=False,
            ),
            *point_trace(f),
        ]

    grey = "#bbbbbb"
    fig = go.Figure()
    fig.add_trace(boxes(rest_corners, name="bodies at rest", color=grey, opacity=0.15))
    x, y, z = lines(pa, pb)
    fig.add_trace(
        go.Scatter3d(
            x=x,
            y=y,
            z=z,
            mode="lines",
            name="elements at rest",
            line={"color": grey, "width": 3},
            hoverinfo="skip",
        )
    )
    fig.add_traces(displaced(1.0))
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
    # fixed axis ranges (the rest box grown by the largest displacement), so the scene does
    # not rescale from frame to frame; the scene fills the panel below the title
    reach = scale * peak
    lo, hi = all_points.min(axis=0) - reach, all_points.max(axis=0) + reach
    fig.update_layout(
        title=f"{machine.name}: mode {index} ({kind}), dominant {mode['dominant_dof']}, "
        f"displacement × {scale:.3g}",
        scene={
            "xaxis": {"title": {"text": "x, m"}, "range": [float(lo[0]), float(hi[0])]},
            "yaxis": {"title": {"text": "y, m"}, "range": [float(lo[1]), float(hi[1])]},
            "zaxis": {"title": {"text": "z, m"}, "range": [float(lo[2]), float(hi[2])]},
            "aspectmode": "data",
            "domain": {"x": [0, 1], "y": [0, 1]},
        },
        margin={"l": 0, "r": 0, "b": 0, "t": 60},
        legend={"orientation": "h", "y": 0, "yanchor": "bottom"},
        uirevision="mode",
        meta={"scale": scale, "peak_m": peak, "size_m": size},
    )
    if frames > 0:
        phases = np.linspace(0.0, 2 * np.pi, frames, endpoint=False)
        fig.frames = [
            go.Frame(
                name=str(k),
                data=displaced(float(np.cos(ph))),
                traces=list(range(2, 6 + bool(mp))),
            )
            for k, ph in enumerate(phases)
        ]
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


#: The trend's limit lines: a natural frequency more than this far from the baseline, %,
#: calls for a look (an isolator at 80 % of its stiffness shifts its modes by about 10 %).
TREND_LIMIT_PERCENT = 5.0
#: Above this many snapshots the trend draws lines without markers.
TREND_MARKERS_MAX = 60


def trend_figure(
    trend: dict[str, Any],
    title: str,
    max_modes: int = 8,
    limit_percent: float = TREND_LIMIT_PERCENT,
) -> go.Figure:
    """Tracked modes' natural-frequency shift from the baseline, % (top, with the limit
    lines at ± ``limit_percent``) and damping ratio, % (bottom, the baseline's dashed)
    against taken_at. At most ``max_modes`` modes, one legend entry each; the date axis
    keeps a bounded number of ticks, so 200 snapshots stay readable."""
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.08)
    snaps = [s for s in trend["snapshots"] if s["modes"]]
    dates = [s["taken_at"] for s in snaps]
    style = "lines+markers" if len(snaps) <= TREND_MARKERS_MAX else "lines"
    palette = plotly_colors.qualitative.Plotly
    for n, b in enumerate(trend["baseline"]["modes"][:max_modes]):
        colour = {"color": palette[n % len(palette)]}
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
                marker=colour,
                hovertemplate="%{x}<br>%{y:+.2f} % (%{customdata:.3f} Hz)",
            ),
            row=1,
            col=1,
        )
        fig.add_trace(
            go.Scatter(x=dates, y=zeta, mode=style, name=name, legendgroup=name, showlegend=False),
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
                    hoverinfo="skip",
                ),
                row=2,
                col=1,
            )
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
    traces: list[go.Scatter] = []
    rows: list[int] = []
    for label in chosen:
        row = 1 if label.rsplit(".", 1)[1] in TRANSLATIONS else 2
        values = response[quantity][label]
        # arrays: plotly validates them at once, a list item by item
        traces.append(go.Scatter(x=np.asarray(t), y=np.asarray(values), name=label, mode="lines"))
        rows.append(row)
        if decay is not None:
            peak = max((abs(v) for v in values), default=0.0)
            env = (peak * decay).tolist()
            style = {"dash": "dot", "width": 1, "color": "#888888"}
            rows.append(row)
            traces.append(
                go.Scatter(
                    x=t + t[::-1],
                    y=env + [-v for v in env[::-1]],
                    name=f"{label} envelope",
                    mode="lines",
                    line=style,
                    legendgroup="envelope",
                    showlegend=False,
                    hoverinfo="skip",
                )
            )
    fig.add_traces(traces, rows=rows, cols=[1] * len(rows))
    vel = quantity == "v"
    fig.update_yaxes(title_text="velocity, m/s" if vel else "displacement, m", row=1, col=1)
    fig.update_yaxes(title_text="angular velocity, rad/s" if vel else "rotation, rad", row=2, col=1)
    fig.update_xaxes(title_text="time, s", row=2, col=1)
    note = f", envelope of the dominant mode (α = {envelope:.3g} 1/s)" if envelope else ""
    fig.update_layout(title=f"{title}: free damped response{note}", legend={"orientation": "h"})
    return fig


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


@functools.cache
def _bode_axes() -> dict[str, Any]:
    """The layout of the Bode chart's two subplots (magnitude over phase, shared x), built
    once: make_subplots took half the chart's time, and it is the same every time."""
    grid = make_subplots(
        rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.08, row_heights=[0.65, 0.35]
    )
    layout: dict[str, Any] = grid.layout.to_plotly_json()
    return layout


def bode_figure(frf: dict[str, Any], title: str) -> go.Figure:
    """FRF magnitude (log) and phase against frequency, natural frequencies marked.

    Built from plain data without plotly's per-property validation (``_validate=False``):
    validating it took 10× the FRF itself; test_chart_cache checks the document against
    the validated figure's."""
    f = frf["frequency_hz"]
    traces: list[dict[str, Any]] = []
    for out in frf["outputs"]:
        common = {"x": f, "name": out["label"], "mode": "lines", "legendgroup": out["label"]}
        traces.append(
            {"type": "scatter", **common, "y": out["magnitude"], "xaxis": "x", "yaxis": "y"}
        )
        traces.append(
            {
                "type": "scatter",
                **common,
                "showlegend": False,
                "y": out["phase_deg"],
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
        for fn in frf["natural_frequencies_hz"]
        for xref, yref in (("x", "y"), ("x2", "y2"))
    ]
    layout["xaxis"] |= {"type": "log"}
    layout["xaxis2"] |= {"type": "log", "title": {"text": "frequency, Hz"}}
    layout["yaxis"] |= {"type": "log", "title": {"text": f"{frf['kind']}, {frf['unit']}"}}
    layout["yaxis2"] |= {"title": {"text": "phase, °"}, "range": [-180, 180], "dtick": 90}
    layout["title"] = {"text": f"{title}: FRF ({frf['kind']}); natural frequencies dotted"}
    return go.Figure(data=traces, layout=layout, _validate=False)


def unbalance_figure(unb: dict[str, Any], zones: dict[str, Any], title: str) -> go.Figure:
    """Velocity RMS (mm/s, worst direction) at each point against drive speed, severity
    limits, resonance zones shaded and the nominal speed marked."""
    rpm = unb["speed_rpm"]
    fig = go.Figure(
        data=[
            go.Scatter(
                x=np.asarray(rpm),  # arrays: validated at once, not item by item
                y=np.asarray(p["velocity_rms_max_mm_s"]),
                mode="lines",
                name=f"{p['label']} ({p['nominal_zone']} at nominal)",
            )
            for p in unb["points"]
        ]
    )
    # every shape and label in one layout update (an add_vrect/add_hline each re-validates
    # the whole layout: with FD-3's 36 zones that was 1.1 s of the chart's 1.2 s)
    shapes: list[dict[str, Any]] = [
        {
            "type": "rect",
            "xref": "x",
            "yref": "y domain",
            "x0": lo,
            "x1": max(hi, lo + 1e-6 * max(rpm[-1], 1.0)),
            "y0": 0,
            "y1": 1,
            "fillcolor": "#e45756",
            "opacity": 0.15,
            "line": {"width": 0},
        }
        # only the zones within the operating range (the sweep's), clipped to it
        for lo, hi in (
            (max(z["drive_rpm"][0], rpm[0]), min(z["drive_rpm"][1], rpm[-1]))
            for z in zones["zones"]
        )
        if hi >= lo
    ]
    annotations: list[dict[str, Any]] = []
    # severity limits: each label sits on its line, and the y range holds every line, so
    # no label is clipped or left floating
    limits = unb["zone_limits_mm_s"]
    values = [x for p in unb["points"] for x in p["velocity_rms_max_mm_s"] if x > 0]
    low = min([*values, min(limits.values())]) / 2
    high = max([*values, max(limits.values())]) * 2
    for name, v in limits.items():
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
    nominal = unb["nominal_rpm"]
    shapes.append(
        {
            "type": "line",
            "xref": "x",
            "yref": "y domain",
            "x0": nominal,
            "x1": nominal,
            "y0": 0,
            "y1": 1,
            "line": {"color": "#222222", "width": 2},
        }
    )
    annotations.append(
        {
            "text": f"nominal {nominal:.0f} rpm ("
            + ", ".join(f"{body} {rpm:.0f} rpm" for body, rpm in unb["nominal_rotor_rpm"].items())
            + ")",
            "showarrow": False,
            "xref": "x",
            "yref": "y domain",
            "x": nominal,
            "y": 1,
            "xanchor": "left",
            "yanchor": "top",
        }
    )
    fig.update_layout(shapes=shapes, annotations=annotations)
    fig.update_layout(
        title=f"{title}: unbalance response ({unb['standard']}); resonance zones shaded"
    )
    fig.update_xaxes(title_text="drive speed, rpm")
    fig.update_yaxes(
        title_text="velocity RMS, mm/s", type="log", range=[np.log10(low), np.log10(high)]
    )
    return fig


def campbell_figure(c: dict[str, Any], title: str) -> go.Figure:
    """Natural frequencies |p|/2π against drive speed, one line per tracked mode (forward
    whirl solid, backward dotted), order lines dashed and critical speeds marked."""
    traces: list[go.Scatter] = []
    rpm = c["speed_rpm"]
    for m in sorted(c["modes"], key=lambda m: (m.get("body", ""), m["mode"])):
        whirl = next((w for w in m["whirl"][1:] if w), "")
        dash = "dot" if whirl == "backward" else "solid"
        traces.append(
            go.Scatter(
                x=m["speed_rpm"],
                y=m["frequency_hz"],
                mode="lines",
                line={"dash": dash, "width": 1.5},
                name=f"mode {m['number']}" + (f" ({whirl})" if whirl else ""),
                # the legend grouped by the body that moves most in the mode
                legendgroup=f"body {m.get('body', '')}",
                legendgrouptitle={"text": f"{m.get('body', 'other')} modes"},
            )
        )
    for line in c["order_lines"]:
        traces.append(
            go.Scatter(
                x=rpm,
                y=line["frequency_hz"],
                mode="lines",
                line={"dash": "dash", "color": "#444444", "width": 1},
                name=f"{line['order']:g}× {line['rotor']}",
                legendgroup="orders",
                legendgrouptitle={"text": "excitation orders"},
            )
        )
    cs = c["critical_speeds"]
    if cs:
        traces.append(
            go.Scatter(
                x=[x["drive_rpm"] for x in cs],
                y=[x["frequency_hz"] for x in cs],
                mode="markers",
                marker={"size": 8, "symbol": "x", "color": "#e45756"},
                name="critical speeds",
                legendgroup="critical",
                legendgrouptitle={"text": "critical speeds"},
                text=[f"{x['order']:g}× {x['rotor']}, mode {x['number']}" for x in cs],
            )
        )
    fig = go.Figure(data=traces)  # one validation for all traces, not one per add_trace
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
