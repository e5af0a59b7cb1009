"""Plotly figures of a modal analysis (``ModalResult.to_dict()``): the natural frequencies and
damping ratios, a mode shape animated in 3D over the machine, and a mode's kinetic energy by
body. SI units on the axes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from app.dynamics import Machine
from app.dynamics.assembly import point_operators
from app.dynamics.shape import (
    BOX_EDGES,
    BOX_TRIANGLES,
    auto_scale,
    box_corners,
    equivalent_box,
    move_rigidly,
)

Array = np.ndarray[Any, Any]
PALETTE = ["#e45756", "#4c78a8", "#54a24b", "#f58518", "#b279a2", "#72b7b2", "#9d755d"]
GREY = "#bbbbbb"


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


@dataclass(frozen=True, eq=False)
class _Geometry:
    """The drawn points of a machine (m, reference axes) at rest and their first-order
    displacements in a mode q (n_bodies × 6): body centres, element ends a and b (ground
    ends: ib −1), each body's equivalent-box corners and the measurement points."""

    pos: Array
    ia: Array
    ib: Array
    pa: Array
    pb: Array
    da: Array
    db: Array
    corners: list[Array]
    rest_corners: Array
    d_corner: Array
    mp_at: Array
    mp_d: Array
    all_points: Array
    size: float
    peak: float

    @classmethod
    def of(cls, machine: Machine, q: Array) -> _Geometry:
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
        db = (
            np.einsum("eij,ej->ei", point_operators(rb), q[np.maximum(ib, 0)])
            if len(ib)
            else rb * 0
        )
        db[ib < 0] = 0.0
        all_points = np.vstack([pos, pa, pb, rest_corners])
        size = float(np.max(np.ptp(all_points, axis=0))) or 1.0
        moves = np.vstack([q[:, :3], da, db, d_corner])
        peak = float(np.max(np.linalg.norm(moves, axis=1), initial=0))
        # measurement points (the analyser's nodes), moving with their bodies
        mp = machine.measurement_points
        mp_body = np.array([machine.body_index[p.body] for p in mp], int)
        mp_local = np.array([p.point for p in mp], float).reshape(-1, 3)
        mp_d = np.einsum("eij,ej->ei", point_operators(mp_local), q[mp_body]) if mp else mp_local
        mp_at = pos[mp_body] + mp_local if mp else mp_local
        return cls(
            pos, ia, ib, pa, pb, da, db, corners, rest_corners, d_corner, mp_at, mp_d,
            all_points, size, peak,
        )  # fmt: skip


def _lines(a: Array, b: Array) -> tuple[list[Any], ...]:
    """Segments a[k]–b[k] as one line trace's x, y, z (None between segments)."""
    xs: list[Any] = []
    ys: list[Any] = []
    zs: list[Any] = []
    for p, r in zip(a.tolist(), b.tolist(), strict=True):
        xs += [p[0], r[0], None]
        ys += [p[1], r[1], None]
        zs += [p[2], r[2], None]
    return xs, ys, zs


class _ModeDrawing:
    """The traces of a machine moved by a mode shape times ``scale`` times a phase factor f
    (cos of the phase, −1 … 1): boxes, body edges, elements, names, measurement points."""

    def __init__(self, machine: Machine, q: Array, geo: _Geometry, scale: float) -> None:
        n = len(machine.bodies)
        self.q, self.geo, self.scale, self.n = q, geo, scale, n
        self.names = [b.name for b in machine.bodies]
        self.owner = np.repeat(np.arange(n), 8)
        self.element_text = [e.name for e in machine.elements for _ in range(3)]
        self.tri = (BOX_TRIANGLES[None, :, :] + 8 * np.arange(n)[:, None, None]).reshape(-1, 3)
        self.face_colour = [PALETTE[k % len(PALETTE)] for k in range(n) for _ in range(12)]
        self.top = np.array([c[:, 2].max() for c in geo.corners]) if n else np.zeros(0)
        self.edge_a = (BOX_EDGES[None, :, 0] + 8 * np.arange(n)[:, None]).ravel()
        self.edge_b = (BOX_EDGES[None, :, 1] + 8 * np.arange(n)[:, None]).ravel()
        mp = machine.measurement_points
        self.has_points = bool(mp)
        self.mp_text = [f"{p.node}" + (f" {p.label}" if p.label else "") for p in mp]

    def boxes(self, points: Array, **style: Any) -> go.Mesh3d:
        """Every body's box, its corners at ``points`` (8 per body)."""
        return go.Mesh3d(
            x=points[:, 0].tolist(),
            y=points[:, 1].tolist(),
            z=points[:, 2].tolist(),
            i=self.tri[:, 0].tolist(),
            j=self.tri[:, 1].tolist(),
            k=self.tri[:, 2].tolist(),
            text=[self.names[k] for k in self.owner],
            hoverinfo="text",
            flatshading=True,
            showlegend=True,
            **style,
        )

    def points(self, f: float) -> list[go.Scatter3d]:
        """The measurement points displaced (none when the machine has none)."""
        if not self.has_points:
            return []
        at = self.geo.mp_at + f * self.scale * self.geo.mp_d
        return [
            go.Scatter3d(
                x=at[:, 0].tolist(),
                y=at[:, 1].tolist(),
                z=at[:, 2].tolist(),
                mode="markers+text",
                name="measurement points (node)",
                marker={"size": 4, "color": "#54a24b", "symbol": "diamond"},
                text=self.mp_text,
            )
        ]

    def displaced(self, f: float) -> list[go.Scatter3d | go.Mesh3d]:
        """The moving traces at phase factor f: boxes, edges, elements, names, points."""
        geo, s, q = self.geo, f * self.scale, self.q
        moved = [move_rigidly(c, geo.pos[k], q[k], s) for k, c in enumerate(geo.corners)]
        centres = geo.pos + s * q[:, :3]
        ex, ey, ez = _lines(geo.pa + s * geo.da, geo.pb + s * geo.db)
        flat = np.vstack(moved) if self.n else np.zeros((0, 3))
        bx, by, bz = _lines(flat[self.edge_a], flat[self.edge_b])
        return [
            self.boxes(flat, name="bodies, displaced", facecolor=self.face_colour, opacity=0.45),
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
                text=self.element_text,
            ),
            # labels above each box, so close bodies' names do not overlap their solids
            go.Scatter3d(
                x=centres[:, 0].tolist(),
                y=centres[:, 1].tolist(),
                z=(centres[:, 2] + self.top + 0.04 * geo.size).tolist(),
                mode="text",
                text=self.names,
                textposition="top center",
                name="body names",
                hoverinfo="skip",
                showlegend=False,
            ),
            *self.points(f),
        ]

    def at_rest(self) -> list[go.Scatter3d | go.Mesh3d]:
        """The machine at rest: grey translucent boxes and the elements."""
        x, y, z = _lines(self.geo.pa, self.geo.pb)
        return [
            self.boxes(self.geo.rest_corners, name="bodies at rest", color=GREY, opacity=0.15),
            go.Scatter3d(
                x=x,
                y=y,
                z=z,
                mode="lines",
                name="elements at rest",
                line={"color": GREY, "width": 3},
                hoverinfo="skip",
            ),
        ]

    def floor(self) -> list[go.Mesh3d]:
        """The floor under the ground points, a margin of a tenth of the size around them
        (none without ground points)."""
        geo = self.geo
        ground = geo.pb[geo.ib < 0] if len(geo.ib) else np.zeros((0, 3))
        if not len(ground):
            return []
        lo = geo.all_points.min(axis=0) - 0.1 * geo.size
        hi = geo.all_points.max(axis=0) + 0.1 * geo.size
        z0 = float(ground[:, 2].min())
        return [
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
        ]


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
    geo = _Geometry.of(machine, q)
    if scale is None:
        scale = auto_scale(geo.size, geo.peak, float(np.abs(q[:, 3:]).max(initial=0.0)))
    draw = _ModeDrawing(machine, q, geo, scale)
    fig = go.Figure()
    for trace in draw.at_rest():
        fig.add_trace(trace)
    fig.add_traces(draw.displaced(1.0))
    for trace in draw.floor():
        fig.add_trace(trace)
    fig.update_layout(**_mode_layout(machine, mode, index, geo, scale))
    if frames > 0:
        phases = np.linspace(0.0, 2 * np.pi, frames, endpoint=False)
        fig.frames = [
            go.Frame(
                name=str(k),
                data=draw.displaced(float(np.cos(ph))),
                traces=list(range(2, 6 + draw.has_points)),
            )
            for k, ph in enumerate(phases)
        ]
    return fig


def _mode_layout(
    machine: Machine, mode: dict[str, Any], index: int, geo: _Geometry, scale: float
) -> dict[str, Any]:
    """The mode figure's layout: its title, and fixed axis ranges (the rest box grown by
    the largest displacement), so the scene does not rescale from frame to frame; the
    scene fills the panel below the title."""
    freq = mode["frequency_hz"]
    kind = "rigid-body mode" if mode["rigid_body"] else f"{freq:.3f} Hz"
    reach = scale * geo.peak
    lo, hi = geo.all_points.min(axis=0) - reach, geo.all_points.max(axis=0) + reach
    return {
        "title": f"{machine.name}: mode {index} ({kind}), dominant {mode['dominant_dof']}, "
        f"displacement × {scale:.3g}",
        "scene": {
            "xaxis": {"title": {"text": "x, m"}, "range": [float(lo[0]), float(hi[0])]},
            "yaxis": {"title": {"text": "y, m"}, "range": [float(lo[1]), float(hi[1])]},
            "zaxis": {"title": {"text": "z, m"}, "range": [float(lo[2]), float(hi[2])]},
            "aspectmode": "data",
            "domain": {"x": [0, 1], "y": [0, 1]},
        },
        "margin": {"l": 0, "r": 0, "b": 0, "t": 60},
        "legend": {"orientation": "h", "y": 0, "yanchor": "bottom"},
        "uirevision": "mode",
        "meta": {"scale": scale, "peak_m": geo.peak, "size_m": geo.size},
    }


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
