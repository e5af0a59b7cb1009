"""Measurement points and measured directions, mapped to the model's coordinates.

A measurement point is a body point (body frame, m) with the node number an analyser's
files use for it. A measured direction is ±X/±Y/±Z of the reference axes, coded as in
universal files (UFF dataset 58, record 6: 1 = +X, 2 = +Y, 3 = +Z, negative = opposite).
A channel (node, direction) is one row of the model: the displacement of that point along
that direction is ``row @ q``; the same row evaluates real and complex mode shapes.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .model import FloatArray, Issue, Machine, ModelError
from .model import MeasurementPoint as MeasurementPoint
from .operating import point_row
from .presets import preset_dict

#: UFF direction codes of the reference axes; a negative code is the opposite sense.
DIRECTION_NAMES = {1: "+X", 2: "+Y", 3: "+Z", -1: "-X", -2: "-Y", -3: "-Z"}


@dataclass(frozen=True)
class Channel:
    """A measured degree of freedom: a node and a UFF direction code (±1..±3)."""

    node: int
    direction: int

    def __str__(self) -> str:
        return f"{self.node}{DIRECTION_NAMES.get(self.direction, f'?{self.direction}')}"


#: A channel in text: the node, then the direction, e.g. ``12+X``, ``3-Z``.
CHANNEL_PATTERN = r"(\d+)([+-][XYZ])"
#: One record of a channel measured more than once: ``1+Z#2`` is its second record.
RECORD_PATTERN = CHANNEL_PATTERN + r"(?:#(\d+))?"
CHANNEL_RULE = "must be a node and direction, e.g. 12+X (node ≥ 1)"


def parse_channel(text: str) -> Channel | None:
    """A channel from its text (``12+X``, case-insensitive, node ≥ 1); None when the text
    is not one. The one channel parser: callers that answer errors use
    :func:`require_channel`."""
    m = re.fullmatch(CHANNEL_PATTERN, text.strip().upper())
    if not m or int(m.group(1)) <= 0:
        return None
    sign = 1 if m.group(2)[0] == "+" else -1
    return Channel(int(m.group(1)), sign * ("XYZ".index(m.group(2)[1]) + 1))


def require_channel(text: str, path: str) -> Channel:
    """:func:`parse_channel`, with ModelError at ``path`` when the text is not a channel."""
    ch = parse_channel(text)
    if ch is None:
        raise ModelError.single(path, CHANNEL_RULE)
    return ch


def parse_record_label(text: str, path: str) -> tuple[Channel, int | None]:
    """``1+Z`` → (Channel(1, 3), None); ``1+Z#2`` → (Channel(1, 3), 2): a channel and,
    when it was measured more than once, which record (1-based). ModelError at ``path``."""
    m = re.fullmatch(RECORD_PATTERN, text.strip().upper())
    k = int(m.group(3)) if m and m.group(3) else None
    if not m or k == 0:
        raise ModelError.single(path, CHANNEL_RULE + ", or 1+Z#2 for a channel's 2nd record")
    return require_channel(m.group(1) + m.group(2), path), k


def direction_vector(code: int) -> FloatArray:
    """Unit vector (reference axes) of a UFF direction code ±1, ±2, ±3."""
    if code not in DIRECTION_NAMES:
        raise ModelError.single("direction", "must be a UFF direction code ±1, ±2 or ±3")
    v = np.zeros(3)
    v[abs(code) - 1] = math.copysign(1.0, code)
    return v


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def parse_points(
    data: Any, machine: Machine, path: str = "measurement_points"
) -> tuple[MeasurementPoint, ...]:
    """Validate ``[{"node", "body", "point": [x, y, z], "label"?}, …]`` against a machine;
    ModelError lists every broken rule with its path."""
    if not isinstance(data, list):
        raise ModelError.single(path, "must be a list of {node, body, point, label?}")
    issues: list[Issue] = []
    out: list[MeasurementPoint] = []
    seen: dict[int, int] = {}
    for i, raw in enumerate(data):
        p = f"{path}[{i}]"
        if not isinstance(raw, Mapping):
            issues.append(Issue(p, "must be an object {node, body, point, label?}"))
            continue
        issues += [
            Issue(f"{p}.{k}", "unknown field")
            for k in raw
            if k not in ("node", "body", "point", "label")
        ]
        node = raw.get("node")
        if isinstance(node, bool) or not isinstance(node, int) or node <= 0:
            issues.append(Issue(f"{p}.node", "must be a positive integer"))
            node = None
        elif node in seen:
            issues.append(Issue(f"{p}.node", f"duplicate node {node} (also at [{seen[node]}])"))
        else:
            seen[node] = i
        body = raw.get("body")
        if body not in machine.body_index:
            issues.append(Issue(f"{p}.body", f"unknown body {body!r}"))
        pt = raw.get("point")
        ok = isinstance(pt, list | tuple) and len(pt) == 3 and all(_number(v) for v in pt)
        if not ok:
            issues.append(Issue(f"{p}.point", "must be 3 finite numbers (body frame, m)"))
        label = raw.get("label")
        if label is not None and not isinstance(label, str):
            issues.append(Issue(f"{p}.label", "must be a string"))
        if node is not None and body in machine.body_index and ok:
            assert isinstance(pt, list | tuple)
            xyz = (float(pt[0]), float(pt[1]), float(pt[2]))
            out.append(MeasurementPoint(node, str(body), xyz, label))
    if issues:
        raise ModelError(issues)
    return tuple(out)


def channel_rows(
    machine: Machine, points: Sequence[MeasurementPoint], channels: Sequence[Channel]
) -> FloatArray:
    """(k × n) rows: row j @ q is the displacement (m) of channel j's point along its
    direction, from the generalised coordinates q. Unknown nodes raise ModelError."""
    by_node = {p.node: p for p in points}
    issues = [
        Issue(f"channels[{j}].node", f"node {c.node} is not a measurement point")
        for j, c in enumerate(channels)
        if c.node not in by_node
    ]
    issues += [
        Issue(f"channels[{j}].direction", "must be a UFF direction code ±1, ±2 or ±3")
        for j, c in enumerate(channels)
        if c.direction not in DIRECTION_NAMES
    ]
    if issues:
        raise ModelError(issues)
    rows = np.zeros((len(channels), machine.n_dof))
    for j, c in enumerate(channels):
        p = by_node[c.node]
        rows[j] = point_row(machine, p.body, p.point, direction_vector(c.direction))[0]
    return rows


def shapes_at(
    machine: Machine,
    points: Sequence[MeasurementPoint],
    channels: Sequence[Channel],
    shapes: np.ndarray[Any, Any],
) -> np.ndarray[Any, Any]:
    """Mode shapes (n × m, real or complex, columns) evaluated at the channels: (k × m)."""
    return np.asarray(channel_rows(machine, points, channels) @ shapes)


def dof_shapes(
    machine: Machine,
    points: Sequence[MeasurementPoint],
    channels: Sequence[Channel],
    values: FloatArray,
    rcond: float = 1e-8,
) -> tuple[list[str], FloatArray]:
    """Rigid-body fit of shapes measured at channels (k × m) to DOF labels: per body, the
    six coordinates that best explain its channels in least squares. Only the coordinates
    the channels determine (non-zero singular directions) are returned, as
    (labels, (len(labels) × m))."""
    rows = channel_rows(machine, points, channels)
    labels: list[str] = []
    blocks: list[FloatArray] = []
    for i in range(len(machine.bodies)):
        cols = slice(6 * i, 6 * i + 6)
        mine = np.flatnonzero(np.abs(rows[:, cols]).sum(axis=1) > 0)
        if not len(mine):
            continue
        T = rows[np.ix_(mine, np.arange(6 * i, 6 * i + 6))]
        q = np.linalg.lstsq(T, values[mine], rcond=rcond)[0]
        # a coordinate is determined when the channels see it (its column is independent)
        _, s, Vt = np.linalg.svd(T)
        null = Vt[np.sum(s > rcond * s[0]) :]
        seen = np.ones(6, bool) if not len(null) else np.abs(null).max(axis=0) < 1e-9
        for k in np.flatnonzero(seen):
            labels.append(machine.dof_labels[6 * i + int(k)])
            blocks.append(q[k])
    return labels, np.array(blocks).reshape(len(labels), values.shape[1])


#: The FD-3 preset's measurement layout (its ``measurement_points``, an assumption like its
#: operating data): four frame points above the isolators and one on the table (nodes
#: 1–5), the spindle's nose and lower end (11, 12), the motor shaft's two ends (21, 22).
FD3_MEASUREMENT_POINTS: tuple[dict[str, Any], ...] = tuple(preset_dict("fd3")["measurement_points"])

#: Hammer references for an FD-3 impact test: the table edge in X, Y and Z, the spindle
#: nose in X and Z, the motor shaft end in Y and Z (the bearing modes need hits on the
#: spindle and the rotor; the frame modes, on the frame).
FD3_REFERENCES: tuple[Channel, ...] = (
    Channel(5, 1),
    Channel(5, 2),
    Channel(5, 3),
    Channel(11, 1),
    Channel(11, 3),
    Channel(21, 2),
    Channel(21, 3),
)


def triaxial(points: Sequence[MeasurementPoint]) -> tuple[Channel, ...]:
    """Channels +X, +Y, +Z at every point (a triaxial accelerometer on each)."""
    return tuple(Channel(p.node, d) for p in points for d in (1, 2, 3))
