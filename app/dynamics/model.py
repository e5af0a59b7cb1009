"""Machine model: rigid bodies joined to each other and to the ground by spring-dampers.

Units are SI throughout: kg, kg·m², m, N/m, N·s/m. Each body has six small-motion
coordinates, in body order: x, y, z (translations of its centre of mass, m) and
rx, ry, rz (small rotations about axes parallel to the reference frame, rad).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ValidationError

from .definition import (
    BodyDefinition,
    ElementDefinition,
    MachineDefinition,
    MeasurementPointDefinition,
    RotorDefinition,
    name_rule,
    structure_issues,
)
from .issues import Issue as Issue  # defined there so the presets need not import the model
from .issues import ModelError as ModelError
from .presets import preset_dict

FloatArray = NDArray[np.float64]

DOF_NAMES: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")
"""The six coordinates of each body, in order."""


def dof_labels(body_names: Sequence[str]) -> list[str]:
    """The DOF labels ``"<body>.x"`` … ``"<body>.rz"`` of bodies in order: the one place
    they are built (the API sends them; the browser never rebuilds them)."""
    return [f"{b}.{d}" for b in body_names for d in DOF_NAMES]


#: Relative tolerance for symmetry of an inertia tensor and for the triangle inequality.
INERTIA_RTOL = 1e-9


@dataclass(frozen=True, eq=False)
class Body:
    """A rigid body.

    mass: kg. inertia: 3×3 tensor about the centre of mass in axes parallel to the
    reference frame, kg·m². position: centre of mass in the reference frame, m.
    """

    name: str
    mass: float
    inertia: FloatArray
    position: FloatArray
    unset: frozenset[str] = frozenset()  # optional fields the definition left out


@dataclass(frozen=True, eq=False)
class Element:
    """A linear spring-damper between two points.

    point_a is in body_a's local frame (origin at its centre of mass), m. With
    ``body_b=None`` the element goes to the ground and point_b is the ground point in
    reference coordinates (used for drawing only); otherwise point_b is in body_b's
    local frame. stiffness [kx, ky, kz] N/m and damping [bx, by, bz] N·s/m act along the
    reference axes on the relative displacement of the two points; rotational_stiffness
    [krx, kry, krz] N·m/rad and rotational_damping N·m·s/rad about the reference axes on
    the relative rotation θ_a − θ_b (θ_b = 0 for the ground). max_static_deflection_m: the
    allowed static deflection, m (None: :data:`DEFAULT_MAX_STATIC_DEFLECTION_M`).
    """

    name: str
    body_a: str
    point_a: FloatArray
    body_b: str | None
    point_b: FloatArray
    stiffness: FloatArray
    damping: FloatArray
    rotational_stiffness: FloatArray = field(default_factory=lambda: np.zeros(3))
    rotational_damping: FloatArray = field(default_factory=lambda: np.zeros(3))
    max_static_deflection_m: float | None = None
    unset: frozenset[str] = frozenset()  # optional fields the definition left out


#: Allowed static deflection of an element without ``max_static_deflection_m``, m (rubber).
DEFAULT_MAX_STATIC_DEFLECTION_M = 0.010


@dataclass(frozen=True, eq=False)
class Rotor:
    """A body that spins in operation (for gyroscopic coupling and unbalance).

    axis: unit spin axis in the body frame (= reference axes). speed_rpm_min/max/nominal:
    its operating speed range, rpm; or tied_to (another rotor's body) and ratio: its speed
    is ratio × that rotor's speed (a belt drive). unbalance_kg_m: m·e, kg·m, at
    unbalance_point (body frame, m). orders: excitation multiples of its speed (1 for
    unbalance; a cutter with z knives adds z).
    """

    body: str
    axis: FloatArray
    speed_rpm_min: float = 0.0
    speed_rpm_max: float = 0.0
    speed_rpm_nominal: float = 0.0
    unbalance_kg_m: float = 0.0
    unbalance_point: FloatArray = field(default_factory=lambda: np.zeros(3))
    orders: tuple[float, ...] = (1.0,)
    tied_to: str | None = None
    ratio: float = 1.0
    unset: frozenset[str] = frozenset()  # optional fields the definition left out


@dataclass(frozen=True)
class MeasurementPoint:
    """A point on a body where a sensor sits or a hammer strikes.

    node: the analyser's node number; body: the body's name; point: (x, y, z) in the
    body frame (origin at its centre of mass), m.
    """

    node: int
    body: str
    point: tuple[float, float, float]
    label: str | None = None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"node": self.node, "body": self.body, "point": list(self.point)}
        if self.label is not None:
            out["label"] = self.label
        return out


@dataclass(frozen=True, eq=False)
class Machine:
    """A validated machine: bodies and elements. Construction checks every rule.

    ``unset`` (here and on bodies, elements, rotors) names the optional fields of the
    definition that were left out: :meth:`to_dict` leaves them out too, so a definition
    goes through the core unchanged.
    """

    name: str
    bodies: tuple[Body, ...]
    elements: tuple[Element, ...]
    description: str = ""
    rotors: tuple[Rotor, ...] = ()
    measurement_points: tuple[MeasurementPoint, ...] = ()
    unset: frozenset[str] = frozenset()
    body_index: Mapping[str, int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        issues = _check_machine(self)
        if issues:
            raise ModelError(issues)
        object.__setattr__(self, "body_index", {b.name: i for i, b in enumerate(self.bodies)})

    @property
    def n_dof(self) -> int:
        """Number of generalised coordinates (6 per body)."""
        return 6 * len(self.bodies)

    @property
    def dof_labels(self) -> list[str]:
        """Labels ``"<body>.<dof>"`` in coordinate order (a new list each time)."""
        return list(self._dof_labels)

    @cached_property
    def _dof_labels(self) -> tuple[str, ...]:
        # built once per machine (immutable): 0.4 ms at 1800 DOF, on every modal analysis
        return tuple(dof_labels([b.name for b in self.bodies]))

    def dof_index(self, label: str) -> int:
        """Index of a DOF label such as ``"spindle.rz"``; KeyError if unknown."""
        body, _, dof = label.rpartition(".")
        if body not in self.body_index or dof not in DOF_NAMES:
            raise KeyError(label)
        return 6 * self.body_index[body] + DOF_NAMES.index(dof)

    @classmethod
    def from_dict(cls, data: Any) -> Machine:
        """Parse and validate a JSON-like definition (:class:`MachineDefinition`)."""
        return _parse_machine(data)

    def to_dict(self) -> dict[str, Any]:
        """The JSON-like definition, suitable for :meth:`from_dict`: the fields of
        :class:`MachineDefinition`, those left out of the source left out."""
        values: dict[str, Any] = {
            "name": self.name,
            "description": self.description,
            "bodies": [_fields(b, BodyDefinition) for b in self.bodies],
            "elements": [_fields(e, ElementDefinition) for e in self.elements],
            "rotors": [_rotor_dict(r) for r in self.rotors],
            "measurement_points": [p.to_dict() for p in self.measurement_points],
        }
        return {k: v for k, v in values.items() if k not in self.unset}


def _plain(value: Any) -> Any:
    return value.tolist() if isinstance(value, np.ndarray) else value


def _fields(obj: Body | Element, model: type[BaseModel]) -> dict[str, Any]:
    """The definition fields of a body or element, in the model's order, given ones only."""
    return {k: _plain(getattr(obj, k)) for k in model.model_fields if k not in obj.unset}


def _rotor_dict(r: Rotor) -> dict[str, Any]:
    d: dict[str, Any] = {"body": r.body, "axis": r.axis.tolist()}
    if r.tied_to is None:
        d["speed_rpm"] = {
            "min": r.speed_rpm_min,
            "max": r.speed_rpm_max,
            "nominal": r.speed_rpm_nominal,
        }
    else:
        d["tied_to"] = {"body": r.tied_to, "ratio": r.ratio}
    d["unbalance_kg_m"] = r.unbalance_kg_m
    d["unbalance_point"] = r.unbalance_point.tolist()
    d["orders"] = list(r.orders)
    return {k: v for k, v in d.items() if k not in r.unset}


# ---------------------------------------------------------------------------
# Semantic checks (run on every Machine)


def _check_name(name: object, path: str) -> list[Issue]:
    if not isinstance(name, str):
        return [Issue(path, "must be a string")]
    if not name.strip():
        return [Issue(path, "must not be empty")]
    if name != name.strip():
        return [Issue(path, "must not start or end with whitespace")]
    why = name_rule(name)
    return [Issue(path, why)] if why else []


def _check_array(value: FloatArray, shape: tuple[int, ...], path: str) -> list[Issue]:
    if not isinstance(value, np.ndarray) or value.shape != shape:
        what = "3×3 matrix" if shape == (3, 3) else f"vector of {shape[0]} numbers"
        return [Issue(path, f"must be a {what}")]
    if not np.isfinite(value).all():
        return [Issue(path, "must contain only finite numbers")]
    return []


#: Hints for the physical rules: what usually causes the broken rule, in the user's terms.
HINT_MOMENTS = "each moment of inertia Ixx, Iyy, Izz must be > 0 (kg·m²)"
HINT_PRODUCTS = "the products of inertia are too large for these moments"
HINT_SYMMETRIC = "enter the same product of inertia on both sides of the diagonal (Ixy = Iyx, …)"
HINT_TRIANGLE = (
    "no real body has one principal moment larger than the other two together: "
    "check the largest moment and the units (kg·m²)"
)
HINT_MASS = "a rigid body needs a positive mass, in kg"
HINT_NEGATIVE = "a spring or a damper cannot be negative: enter 0 for a direction without one"
HINT_UNKNOWN_BODY = "use the name of a body in the Bodies table (names are case-sensitive)"
HINT_SELF = "leave body B empty to attach the element to the floor"
HINT_UNITS = "check the units: the format is SI (kg, kg·m², m, N/m, N·s/m, kg·m)"


def _check_inertia(inertia: FloatArray, path: str) -> list[Issue]:
    scale = float(np.max(np.abs(inertia)))
    moments_positive = bool(np.all(np.diag(inertia) > 0.0))
    definite_hint = HINT_PRODUCTS if moments_positive else HINT_MOMENTS
    if scale == 0.0:
        return [Issue(path, "not positive definite", HINT_MOMENTS)]
    if float(np.abs(inertia - inertia.T).max()) > INERTIA_RTOL * scale:
        return [Issue(path, "not symmetric", HINT_SYMMETRIC)]
    principal = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    if principal[0] <= 0.0:
        return [Issue(path, "not positive definite", definite_hint)]
    i1, i2, i3 = principal  # ascending: the largest must not exceed the sum of the others
    if i3 > (i1 + i2) * (1.0 + INERTIA_RTOL):
        return [
            Issue(
                path,
                "principal moments violate the triangle inequality "
                f"({i3:.6g} > {i1:.6g} + {i2:.6g})",
                HINT_TRIANGLE,
            )
        ]
    return []


def _check_unique_name(name: str, field: str, i: int, seen: dict[str, int]) -> list[Issue]:
    """Name rules for ``field[i].name``; records valid names in ``seen``."""
    path = f"{field}[{i}].name"
    issues = _check_name(name, path)
    if issues:
        return issues
    if name in seen:
        return [
            Issue(
                path,
                f"duplicate name '{name}' (also {field}[{seen[name]}])",
                f"each row needs a name of its own (row {seen[name] + 1} has it already)",
            )
        ]
    seen[name] = i
    return []


def _check_machine(m: Machine) -> list[Issue]:
    """Every rule of a machine, one small function per part."""
    issues = _check_name(m.name, "name")
    bodies: dict[str, int] = {}
    issues += _check_bodies(m, bodies)
    issues += _check_elements(m, bodies)
    issues += _check_rotors(m, bodies)
    issues += _check_points(m, bodies)
    return issues + _check_plausible(m)


def _check_body(b: Body, p: str) -> list[Issue]:
    issues: list[Issue] = []
    if not isinstance(b.mass, float | int) or not math.isfinite(b.mass):
        issues.append(Issue(f"{p}.mass", "must be a finite number"))
    elif b.mass <= 0:
        issues.append(Issue(f"{p}.mass", "must be > 0", HINT_MASS))
    inertia_issues = _check_array(b.inertia, (3, 3), f"{p}.inertia")
    if not inertia_issues and float(np.abs(b.inertia).max()) > PLAUSIBLE["inertia"][1]:
        # before the eigenvalues: LAPACK does not converge on entries near overflow
        inertia_issues = [Issue(f"{p}.inertia", plausible_rule("inertia"))]
    issues += inertia_issues or _check_inertia(b.inertia, f"{p}.inertia")
    issues += _check_array(b.position, (3,), f"{p}.position")
    return issues


def _check_bodies(m: Machine, seen: dict[str, int]) -> list[Issue]:
    """Body rules; records the valid body names in ``seen``."""
    issues: list[Issue] = []
    if not m.bodies:
        issues.append(Issue("bodies", "must contain at least one body"))
    for i, b in enumerate(m.bodies):
        issues += _check_unique_name(b.name, "bodies", i, seen)
        issues += _check_body(b, f"bodies[{i}]")
    return issues


def _check_element(e: Element, p: str, bodies: dict[str, int]) -> list[Issue]:
    issues: list[Issue] = []
    if not isinstance(e.body_a, str) or e.body_a not in bodies:
        issues.append(Issue(f"{p}.body_a", f"unknown body {e.body_a!r}", HINT_UNKNOWN_BODY))
    if e.body_b is not None:
        if not isinstance(e.body_b, str) or e.body_b not in bodies:
            issues.append(Issue(f"{p}.body_b", f"unknown body {e.body_b!r}", HINT_UNKNOWN_BODY))
        elif e.body_b == e.body_a:
            issues.append(Issue(f"{p}.body_b", f"joins body '{e.body_a}' to itself", HINT_SELF))
    issues += _check_array(e.point_a, (3,), f"{p}.point_a")
    issues += _check_array(e.point_b, (3,), f"{p}.point_b")
    vectors = (
        ("stiffness", e.stiffness),
        ("damping", e.damping),
        ("rotational_stiffness", e.rotational_stiffness),
        ("rotational_damping", e.rotational_damping),
    )
    limit = e.max_static_deflection_m
    if limit is not None and not (math.isfinite(limit) and limit > 0):
        issues.append(Issue(f"{p}.max_static_deflection_m", "must be > 0 (m)"))
    for key, vec in vectors:
        vec_issues = _check_array(vec, (3,), f"{p}.{key}")
        issues += vec_issues
        if not vec_issues:
            issues += [
                Issue(f"{p}.{key}[{j}]", "must be >= 0", HINT_NEGATIVE)
                for j in range(3)
                if vec[j] < 0
            ]
    return issues


def _check_elements(m: Machine, bodies: dict[str, int]) -> list[Issue]:
    issues: list[Issue] = []
    names: dict[str, int] = {}
    for i, e in enumerate(m.elements):
        issues += _check_unique_name(e.name, "elements", i, names)
        issues += _check_element(e, f"elements[{i}]", bodies)
    return issues


def _check_rotors(m: Machine, bodies: dict[str, int]) -> list[Issue]:
    issues: list[Issue] = []
    spinning: dict[str, int] = {}
    for i, r in enumerate(m.rotors):
        p = f"rotors[{i}]"
        if r.body not in bodies:
            issues.append(Issue(f"{p}.body", f"unknown body {r.body!r}", HINT_UNKNOWN_BODY))
        elif r.body in spinning:
            issues.append(
                Issue(f"{p}.body", f"body '{r.body}' is already rotors[{spinning[r.body]}]")
            )
        else:
            spinning[r.body] = i
        axis_issues = _check_array(r.axis, (3,), f"{p}.axis")
        if not axis_issues and float(np.linalg.norm(r.axis)) == 0.0:
            axis_issues = [
                Issue(
                    f"{p}.axis",
                    "must not be zero",
                    "give the spin axis in the body frame, e.g. 0, 0, 1",
                )
            ]
        issues += axis_issues
        issues += _check_array(r.unbalance_point, (3,), f"{p}.unbalance_point")
        if not math.isfinite(r.unbalance_kg_m) or r.unbalance_kg_m < 0:
            issues.append(Issue(f"{p}.unbalance_kg_m", "must be a finite number >= 0"))
        if not r.orders or any(not math.isfinite(o) or o <= 0 for o in r.orders):
            issues.append(Issue(f"{p}.orders", "must be a non-empty list of numbers > 0"))
        if r.tied_to is None:
            lo, hi, nom = r.speed_rpm_min, r.speed_rpm_max, r.speed_rpm_nominal
            if not all(math.isfinite(v) for v in (lo, hi, nom)) or lo < 0:
                issues.append(Issue(f"{p}.speed_rpm", "min, max, nominal must be finite, min >= 0"))
            elif not lo <= nom <= hi or hi <= 0:
                issues.append(
                    Issue(
                        f"{p}.speed_rpm",
                        "needs min <= nominal <= max and max > 0",
                        f"the nominal speed ({nom:g} rpm) must lie between "
                        f"min ({lo:g}) and max ({hi:g})",
                    )
                )
        elif not math.isfinite(r.ratio) or r.ratio <= 0:
            issues.append(Issue(f"{p}.tied_to.ratio", "must be > 0"))
    for i, r in enumerate(m.rotors):
        if r.tied_to is not None:
            target = next((x for x in m.rotors if x.body == r.tied_to), None)
            if target is None:
                issues.append(Issue(f"rotors[{i}].tied_to.body", f"no rotor on body {r.tied_to!r}"))
            elif target.tied_to is not None:
                issues.append(
                    Issue(
                        f"rotors[{i}].tied_to.body",
                        "must be a rotor with its own speed_rpm (no chains)",
                    )
                )
    return issues


def _check_points(m: Machine, bodies: dict[str, int]) -> list[Issue]:
    """Measurement points: a known body, a unique positive node, a finite point."""
    issues: list[Issue] = []
    nodes: dict[int, int] = {}
    for i, pt in enumerate(m.measurement_points):
        p = f"measurement_points[{i}]"
        if isinstance(pt.node, bool) or not isinstance(pt.node, int) or pt.node <= 0:
            issues.append(Issue(f"{p}.node", "must be a positive integer"))
        elif pt.node in nodes:
            issues.append(
                Issue(
                    f"{p}.node",
                    f"duplicate node {pt.node} (also measurement_points[{nodes[pt.node]}])",
                )
            )
        else:
            nodes[pt.node] = i
        if pt.body not in bodies:
            issues.append(Issue(f"{p}.body", f"unknown body {pt.body!r}"))
        if len(pt.point) != 3 or not all(math.isfinite(v) for v in pt.point):
            issues.append(Issue(f"{p}.point", "must be 3 finite numbers (body frame, m)"))
    return issues


# ---------------------------------------------------------------------------
# Plausibility and text rules (named ranges; finite but extreme numbers break the solvers)

#: (low, high) of each physical quantity; a value outside is refused with the rule's name.
#: Wide enough for any machine from a watch to a turbine set, narrow enough that squares
#: and cubes of the values (in M, C and their eigenproblems) stay far from overflow.
PLAUSIBLE: dict[str, tuple[float, float, str]] = {
    "mass": (1e-6, 1e9, "kg"),
    "inertia": (1e-12, 1e12, "kg·m²"),  # principal moments; |entries| at most high
    "coordinate": (0.0, 1e4, "m"),  # |x|, |y|, |z| of positions and points
    "stiffness": (0.0, 1e13, "N/m"),
    "damping": (0.0, 1e10, "N·s/m"),
    "rotational_stiffness": (0.0, 1e13, "N·m/rad"),
    "rotational_damping": (0.0, 1e10, "N·m·s/rad"),
    "speed_rpm": (0.0, 1e6, "rpm"),
    "unbalance_kg_m": (0.0, 1e3, "kg·m"),
    "order": (1e-3, 1e3, "× speed"),
    "ratio": (1e-3, 1e3, ""),
    "frequency_hz": (1e-6, 1e7, "Hz"),  # analysis frequencies (harmonic, FRF band)
    "force": (0.0, 1e12, "N or N·m"),
    "factor": (0.0, 1e3, ""),  # condition factors (stiffness, damping)
}


def plausible_rule(quantity: str) -> str:
    """The rule's text, e.g. 'mass: must be between 1e-06 and 1e+09 kg (PLAUSIBLE mass)'."""
    lo, hi, unit = PLAUSIBLE[quantity]
    where = f"between {lo:g} and {hi:g}" if lo > 0 else f"at most {hi:g} in magnitude"
    return f"must be {where} {unit} (plausible {quantity})".replace("  ", " ").rstrip()


def _out_of_range(values: Any, quantity: str) -> bool:
    lo, hi, _ = PLAUSIBLE[quantity]
    a = np.abs(np.asarray(values, dtype=float))
    if not np.isfinite(a).all():
        return False  # reported by the finiteness rules
    return bool((a > hi).any() or (lo > 0 and (a < lo).any()))


def _check_plausible(m: Machine) -> list[Issue]:
    """Named plausibility ranges (PLAUSIBLE) on every number of a machine."""
    issues: list[Issue] = []

    def rule(values: Any, quantity: str, path: str) -> None:
        if _out_of_range(values, quantity):
            issues.append(Issue(path, plausible_rule(quantity), HINT_UNITS))

    for i, b in enumerate(m.bodies):
        p = f"bodies[{i}]"
        if isinstance(b.mass, float | int) and b.mass > 0:  # else refused above
            rule(b.mass, "mass", f"{p}.mass")
        inertia = b.inertia
        if (
            isinstance(inertia, np.ndarray)
            and inertia.shape == (3, 3)
            and np.isfinite(inertia).all()
            and float(np.abs(inertia).max()) <= PLAUSIBLE["inertia"][1]  # else refused above
        ):
            principal = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
            if principal[0] > 0:
                rule(principal, "inertia", f"{p}.inertia")
        rule(b.position, "coordinate", f"{p}.position")
    for i, e in enumerate(m.elements):
        p = f"elements[{i}]"
        rule(e.point_a, "coordinate", f"{p}.point_a")
        rule(e.point_b, "coordinate", f"{p}.point_b")
        rule(e.stiffness, "stiffness", f"{p}.stiffness")
        rule(e.damping, "damping", f"{p}.damping")
        rule(e.rotational_stiffness, "rotational_stiffness", f"{p}.rotational_stiffness")
        rule(e.rotational_damping, "rotational_damping", f"{p}.rotational_damping")
        if e.max_static_deflection_m is not None:
            rule(e.max_static_deflection_m, "coordinate", f"{p}.max_static_deflection_m")
    for i, r in enumerate(m.rotors):
        p = f"rotors[{i}]"
        rule(r.unbalance_point, "coordinate", f"{p}.unbalance_point")
        rule(r.unbalance_kg_m, "unbalance_kg_m", f"{p}.unbalance_kg_m")
        if r.orders and all(o > 0 for o in r.orders):
            rule(r.orders, "order", f"{p}.orders")
        if r.tied_to is None:
            rule(
                [r.speed_rpm_min, r.speed_rpm_max, r.speed_rpm_nominal],
                "speed_rpm",
                f"{p}.speed_rpm",
            )
        elif r.ratio > 0:
            rule(r.ratio, "ratio", f"{p}.tied_to.ratio")
    for i, pt in enumerate(m.measurement_points):
        rule(pt.point, "coordinate", f"measurement_points[{i}].point")
    return issues


# ---------------------------------------------------------------------------
# Parsing: the structure is the definition's (app.dynamics.definition), the rules the above


def _definition_issues(d: MachineDefinition) -> list[Issue]:
    """Structural rules across fields that the models alone do not express."""
    issues: list[Issue] = []
    for i, e in enumerate(d.elements):
        if e.body_b is not None and e.point_b is None:
            issues.append(Issue(f"elements[{i}].point_b", "required (with body_b)"))
    for i, r in enumerate(d.rotors):
        if (r.speed_rpm is None) == (r.tied_to is None):
            issues.append(
                Issue(
                    f"rotors[{i}]",
                    "needs either speed_rpm {min, max, nominal} or tied_to {body, ratio}",
                )
            )
    return issues


def _unset(model: BaseModel) -> frozenset[str]:
    return frozenset(set(type(model).model_fields) - model.model_fields_set)


def _body(b: BodyDefinition) -> Body:
    return Body(
        name=b.name,
        mass=b.mass,
        inertia=np.array(b.inertia, dtype=float),
        position=np.array(b.position, dtype=float),
        unset=_unset(b),
    )


def _element(e: ElementDefinition, positions: Mapping[str, FloatArray]) -> Element:
    point_a = np.array(e.point_a, dtype=float)
    if e.point_b is None:  # ground point defaults to where point_a sits at rest
        point_b = positions.get(e.body_a, np.zeros(3)) + point_a
    else:
        point_b = np.array(e.point_b, dtype=float)
    return Element(
        name=e.name,
        body_a=e.body_a,
        point_a=point_a,
        body_b=e.body_b,
        point_b=point_b,
        stiffness=np.array(e.stiffness, dtype=float),
        damping=np.array(e.damping, dtype=float),
        rotational_stiffness=np.array(e.rotational_stiffness, dtype=float),
        rotational_damping=np.array(e.rotational_damping, dtype=float),
        max_static_deflection_m=e.max_static_deflection_m,
        unset=_unset(e),
    )


def _rotor(r: RotorDefinition) -> Rotor:
    sp, td = r.speed_rpm, r.tied_to
    return Rotor(
        body=r.body,
        axis=np.array(r.axis, dtype=float),
        speed_rpm_min=sp.min if sp else 0.0,
        speed_rpm_max=sp.max if sp else 0.0,
        speed_rpm_nominal=sp.nominal if sp else 0.0,
        unbalance_kg_m=r.unbalance_kg_m,
        unbalance_point=np.array(r.unbalance_point, dtype=float),
        orders=tuple(r.orders),
        tied_to=td.body if td else None,
        ratio=td.ratio if td else 1.0,
        unset=_unset(r),
    )


def _point(p: MeasurementPointDefinition) -> MeasurementPoint:
    x, y, z = (float(v) for v in p.point)
    return MeasurementPoint(node=p.node, body=p.body, point=(x, y, z), label=p.label)


def machine_from_definition(d: MachineDefinition) -> Machine:
    """A validated Machine from a parsed definition; ModelError lists every broken rule."""
    issues = _definition_issues(d)
    if issues:
        raise ModelError(issues)
    bodies = tuple(_body(b) for b in d.bodies)
    positions = {b.name: b.position for b in bodies}
    return Machine(
        name=d.name,
        bodies=bodies,
        elements=tuple(_element(e, positions) for e in d.elements),
        description=d.description,
        rotors=tuple(_rotor(r) for r in d.rotors),
        measurement_points=tuple(_point(p) for p in d.measurement_points),
        unset=_unset(d),
    )


def _parse_machine(data: Any) -> Machine:
    try:
        d = MachineDefinition.model_validate(data)
    except ValidationError as exc:
        raise ModelError([Issue(p, r) for p, r in structure_issues(exc, data)]) from None
    return machine_from_definition(d)


def load_preset(name: str) -> Machine:
    """A preset as a validated :class:`Machine`."""
    return Machine.from_dict(preset_dict(name))
