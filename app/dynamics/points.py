"""Points on a machine's bodies: a body point's displacement from q, point specs checked
(body, point, direction) and the generalised force of a force and moment at a point. SI
units; points in the body frame, m."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .assembly import point_operators
from .model import FloatArray, Issue, Machine, ModelError
from .spin import (
    ComplexArray,
    unit_vector,
)


def point_row(machine: Machine, body: str, point: Any, direction: Any = None) -> FloatArray:
    """(3 × n) displacement of a body point (body frame, m) from q, or (1 × n) along a
    direction (unit vector in reference axes)."""
    i = machine.body_index[body]
    T = np.zeros((3, machine.n_dof))
    T[:, 6 * i : 6 * i + 6] = point_operators(np.asarray([point], float))[0]
    if direction is None:
        return T
    return np.asarray(unit_vector(np.asarray(direction, float)) @ T)[None, :]


def check_point(
    machine: Machine, spec: Any, path: str, need_direction: bool
) -> tuple[str, FloatArray, FloatArray | None]:
    """Validate ``{"body", "point"?: [x,y,z], "direction"?: [dx,dy,dz] or "x"|"y"|"z"}``."""
    issues: list[Issue] = []
    if not isinstance(spec, Mapping):
        raise ModelError.single(path, "must be an object {body, point?, direction?}")
    body = spec.get("body")
    if body not in machine.body_index:
        issues.append(Issue(f"{path}.body", f"unknown body {body!r}"))
    point = np.asarray(spec.get("point", [0.0, 0.0, 0.0]), dtype=object)
    try:
        point = np.asarray(spec.get("point", [0.0, 0.0, 0.0]), float)
        if point.shape != (3,) or not np.isfinite(point).all():
            raise ValueError
    except (TypeError, ValueError):
        issues.append(Issue(f"{path}.point", "must be 3 finite numbers (body frame, m)"))
    direction = spec.get("direction")
    d: FloatArray | None = None
    if isinstance(direction, str):
        axes = {"x": [1.0, 0, 0], "y": [0, 1.0, 0], "z": [0, 0, 1.0]}
        if direction not in axes:
            issues.append(Issue(f"{path}.direction", "must be 'x', 'y', 'z' or a vector"))
        else:
            d = np.asarray(axes[direction])
    elif direction is not None:
        try:
            d = np.asarray(direction, float)
            if d.shape != (3,) or not np.isfinite(d).all() or np.linalg.norm(d) == 0:
                raise ValueError
        except (TypeError, ValueError):
            issues.append(Issue(f"{path}.direction", "must be 3 finite numbers, not all zero"))
    elif need_direction:
        issues.append(Issue(f"{path}.direction", "required"))
    unknown = set(spec) - {"body", "point", "direction", "force", "moment", "label", "phase_deg"}
    issues += [Issue(f"{path}.{k}", "unknown field") for k in sorted(unknown)]
    if issues:
        raise ModelError(issues)
    return str(body), point, d


def generalized_force(
    machine: Machine,
    body: str,
    point: Any,
    force: Any,
    moment: Any = None,
) -> ComplexArray:
    """Generalised force (n) of a force (N) at a body point and a moment (N·m) on the body."""
    f = np.zeros(machine.n_dof, dtype=complex)
    i = machine.body_index[body]
    T = point_operators(np.asarray([point], float))[0]
    f[6 * i : 6 * i + 6] += T.T @ np.asarray(force, complex)
    if moment is not None:
        f[6 * i + 3 : 6 * i + 6] += np.asarray(moment, complex)
    return f


def default_points(machine: Machine) -> list[dict[str, Any]]:
    return [
        {"body": b.name, "point": [0.0, 0.0, 0.0], "label": f"{b.name} centre"}
        for b in machine.bodies
    ]
