"""Technical condition of a machine: per-element stiffness and damping factors.

A condition ``{"isolator-1": {"stiffness": 0.7, "damping": 1.0}}`` scales the element's
stiffness and damping relative to the machine's definition (a worn isolator, a loose
bearing). A factor is a number or [fx, fy, fz] per axis; omitted elements and factors are 1.
A bushing's rotational stiffness and damping scale with the same factors (per axis: about
x, y, z).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from .model import PLAUSIBLE, Issue, Machine, ModelError, plausible_rule

FACTOR_KEYS = ("stiffness", "damping")


def _factor(value: Any, path: str, issues: list[Issue]) -> np.ndarray[Any, Any] | None:
    values = value if isinstance(value, list | tuple) else [value]
    if len(values) not in (1, 3):
        issues.append(Issue(path, "must be a number or a vector of 3 numbers"))
        return None
    out = []
    for j, v in enumerate(values):
        p = path if len(values) == 1 else f"{path}[{j}]"
        if isinstance(v, bool) or not isinstance(v, int | float):
            issues.append(Issue(p, "must be a number"))
        elif not math.isfinite(v):
            issues.append(Issue(p, "must be a finite number"))
        elif v < 0:
            issues.append(Issue(p, "must be >= 0"))
        elif v > PLAUSIBLE["factor"][1]:
            issues.append(Issue(p, plausible_rule("factor")))
        else:
            out.append(float(v))
    if len(out) != len(values):
        return None
    return np.array(out * 3 if len(out) == 1 else out)


def apply_condition(machine: Machine, condition: Any, path: str = "condition") -> Machine:
    """The machine with the condition's factors applied; ModelError names the bad field."""
    if condition is None:
        return machine
    if not isinstance(condition, Mapping):
        raise ModelError.single(path, "must be an object {element name: {stiffness, damping}}")
    names = {e.name: i for i, e in enumerate(machine.elements)}
    issues: list[Issue] = []
    scaled: dict[int, dict[str, np.ndarray[Any, Any]]] = {}
    for name, factors in condition.items():
        p = f"{path}.{name}"
        if name not in names:
            issues.append(Issue(p, "unknown element"))
            continue
        if not isinstance(factors, Mapping):
            issues.append(Issue(p, "must be an object {stiffness?, damping?}"))
            continue
        for key, value in factors.items():
            if key not in FACTOR_KEYS:
                issues.append(Issue(f"{p}.{key}", "unknown field (stiffness or damping)"))
                continue
            f = _factor(value, f"{p}.{key}", issues)
            if f is not None:
                scaled.setdefault(names[name], {})[key] = f
    if issues:
        raise ModelError(issues)
    elements = list(machine.elements)
    for i, factors in scaled.items():
        e = elements[i]
        elements[i] = replace(
            e,
            stiffness=e.stiffness * factors.get("stiffness", 1.0),
            damping=e.damping * factors.get("damping", 1.0),
            rotational_stiffness=e.rotational_stiffness * factors.get("stiffness", 1.0),
            rotational_damping=e.rotational_damping * factors.get("damping", 1.0),
        )
    return replace(machine, elements=tuple(elements))
