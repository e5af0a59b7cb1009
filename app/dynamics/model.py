"""Machine model: rigid bodies joined to each other and to the ground by spring-dampers.

Units are SI throughout: kg, kg·m², m, N/m, N·s/m. Each body has six small-motion
coordinates, in body order: x, y, z (translations of its centre of mass, m) and
rx, ry, rz (small rotations about axes parallel to the reference frame, rad).
"""

from __future__ import annotations

import math
import unicodedata
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

DOF_NAMES: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")
"""The six coordinates of each body, in order."""

#: Relative tolerance for symmetry of an inertia tensor and for the triangle inequality.
INERTIA_RTOL = 1e-9


@dataclass(frozen=True)
class Issue:
    """One broken rule: ``path`` locates the field (``bodies[1].inertia``), ``rule`` says what."""

    path: str
    rule: str

    def __str__(self) -> str:
        return f"{self.path}: {self.rule}" if self.path else self.rule


class ModelError(ValueError):
    """Invalid machine definition or analysis input; carries every :class:`Issue` found."""

    def __init__(self, issues: Sequence[Issue]) -> None:
        self.issues: tuple[Issue, ...] = tuple(issues)
        super().__init__("; ".join(str(i) for i in self.issues))

    @classmethod
    def single(cls, path: str, rule: str) -> ModelError:
        return cls([Issue(path, rule)])

    def prefixed(self, prefix: str) -> ModelError:
        """The same issues with ``prefix`` (e.g. ``"machine."``) before each path."""
        if not prefix:
            return self
        return ModelError(
            [
                Issue(f"{prefix}{i.path}" if i.path else prefix.rstrip("."), i.rule)
                for i in self.issues
            ]
        )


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


@dataclass(frozen=True, eq=False)
class Element:
    """A linear spring-damper between two points.

    point_a is in body_a's local frame (origin at its centre of mass), m. With
    ``body_b=None`` the element goes to the ground and point_b is the ground point in
    reference coordinates (used for drawing only); otherwise point_b is in body_b's
    local frame. stiffness [kx, ky, kz] N/m and damping [bx, by, bz] N·s/m act along the
    reference axes on the relative displacement of the two points.
    """

    name: str
    body_a: str
    point_a: FloatArray
    body_b: str | None
    point_b: FloatArray
    stiffness: FloatArray
    damping: FloatArray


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


@dataclass(frozen=True, eq=False)
class Machine:
    """A validated machine: bodies and elements. Construction checks every rule."""

    name: str
    bodies: tuple[Body, ...]
    elements: tuple[Element, ...]
    description: str = ""
    rotors: tuple[Rotor, ...] = ()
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
        """Labels ``"<body>.<dof>"`` in coordinate order."""
        return [f"{b.name}.{d}" for b in self.bodies for d in DOF_NAMES]

    def dof_index(self, label: str) -> int:
        """Index of a DOF label such as ``"spindle.rz"``; KeyError if unknown."""
        body, _, dof = label.rpartition(".")
        if body not in self.body_index or dof not in DOF_NAMES:
            raise KeyError(label)
        return 6 * self.body_index[body] + DOF_NAMES.index(dof)

    @classmethod
    def from_dict(cls, data: Any) -> Machine:
        """Parse and validate a JSON-like definition (see :func:`machine_to_dict`)."""
        return _parse_machine(data)

    def to_dict(self) -> dict[str, Any]:
        """The JSON-like definition, suitable for :meth:`from_dict`."""
        out = self._to_dict()
        if self.rotors:
            out["rotors"] = [_rotor_dict(r) for r in self.rotors]
        return out

    def _to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "description": self.description,
            "bodies": [
                {
                    "name": b.name,
                    "mass": b.mass,
                    "inertia": b.inertia.tolist(),
                    "position": b.position.tolist(),
                }
                for b in self.bodies
            ],
            "elements": [
                {
                    "name": e.name,
                    "body_a": e.body_a,
                    "point_a": e.point_a.tolist(),
                    "body_b": e.body_b,
                    "point_b": e.point_b.tolist(),
                    "stiffness": e.stiffness.tolist(),
                    "damping": e.damping.tolist(),
                }
                for e in self.elements
            ],
        }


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
    return d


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


def _check_inertia(inertia: FloatArray, path: str) -> list[Issue]:
    scale = float(np.max(np.abs(inertia)))
    if scale == 0.0:
        return [Issue(path, "not positive definite")]
    if float(np.abs(inertia - inertia.T).max()) > INERTIA_RTOL * scale:
        return [Issue(path, "not symmetric")]
    principal = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    if principal[0] <= 0.0:
        return [Issue(path, "not positive definite")]
    i1, i2, i3 = principal  # ascending: the largest must not exceed the sum of the others
    if i3 > (i1 + i2) * (1.0 + INERTIA_RTOL):
        return [
            Issue(
                path,
                "principal moments violate the triangle inequality "
                f"({i3:.6g} > {i1:.6g} + {i2:.6g})",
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
        return [Issue(path, f"duplicate name '{name}' (also {field}[{seen[name]}])")]
    seen[name] = i
    return []


def _check_machine(m: Machine) -> list[Issue]:
    issues = _check_name(m.name, "name")
    if not m.bodies:
        issues.append(Issue("bodies", "must contain at least one body"))
    seen: dict[str, int] = {}
    for i, b in enumerate(m.bodies):
        p = f"bodies[{i}]"
        issues += _check_unique_name(b.name, "bodies", i, seen)
        if not isinstance(b.mass, float | int) or not math.isfinite(b.mass):
            issues.append(Issue(f"{p}.mass", "must be a finite number"))
        elif b.mass <= 0:
            issues.append(Issue(f"{p}.mass", "must be > 0"))
        inertia_issues = _check_array(b.inertia, (3, 3), f"{p}.inertia")
        if not inertia_issues and float(np.abs(b.inertia).max()) > PLAUSIBLE["inertia"][1]:
            # before the eigenvalues: LAPACK does not converge on entries near overflow
            inertia_issues = [Issue(f"{p}.inertia", plausible_rule("inertia"))]
        issues += inertia_issues or _check_inertia(b.inertia, f"{p}.inertia")
        issues += _check_array(b.position, (3,), f"{p}.position")
    element_names: dict[str, int] = {}
    for i, e in enumerate(m.elements):
        p = f"elements[{i}]"
        issues += _check_unique_name(e.name, "elements", i, element_names)
        if not isinstance(e.body_a, str) or e.body_a not in seen:
            issues.append(Issue(f"{p}.body_a", f"unknown body {e.body_a!r}"))
        if e.body_b is not None:
            if not isinstance(e.body_b, str) or e.body_b not in seen:
                issues.append(Issue(f"{p}.body_b", f"unknown body {e.body_b!r}"))
            elif e.body_b == e.body_a:
                issues.append(Issue(f"{p}.body_b", f"joins body '{e.body_a}' to itself"))
        issues += _check_array(e.point_a, (3,), f"{p}.point_a")
        issues += _check_array(e.point_b, (3,), f"{p}.point_b")
        for key, vec in (("stiffness", e.stiffness), ("damping", e.damping)):
            vec_issues = _check_array(vec, (3,), f"{p}.{key}")
            issues += vec_issues
            if not vec_issues:
                issues += [Issue(f"{p}.{key}[{j}]", "must be >= 0") for j in range(3) if vec[j] < 0]
    issues += _check_rotors(m, seen)
    return issues + _check_plausible(m)


def _check_rotors(m: Machine, bodies: dict[str, int]) -> list[Issue]:
    issues: list[Issue] = []
    spinning: dict[str, int] = {}
    for i, r in enumerate(m.rotors):
        p = f"rotors[{i}]"
        if r.body not in bodies:
            issues.append(Issue(f"{p}.body", f"unknown body {r.body!r}"))
        elif r.body in spinning:
            issues.append(
                Issue(f"{p}.body", f"body '{r.body}' is already rotors[{spinning[r.body]}]")
            )
        else:
            spinning[r.body] = i
        axis_issues = _check_array(r.axis, (3,), f"{p}.axis")
        if not axis_issues and float(np.linalg.norm(r.axis)) == 0.0:
            axis_issues = [Issue(f"{p}.axis", "must not be zero")]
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
                issues.append(Issue(f"{p}.speed_rpm", "needs min <= nominal <= max and max > 0"))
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
            issues.append(Issue(path, plausible_rule(quantity)))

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
    return issues


def name_rule(name: str) -> str | None:
    """Why ``name`` is not a valid name (None if it is): NFC-normalised, and no control,
    format (zero-width, bidi overrides), surrogate, private-use, unassigned characters or
    line and paragraph separators."""
    if unicodedata.normalize("NFC", name) != name:
        return "must be NFC-normalised Unicode"
    for ch in name:
        if unicodedata.category(ch) in ("Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp"):
            return (
                f"must not contain control or invisible characters (U+{ord(ch):04X} "
                f"{unicodedata.name(ch, 'unnamed')})"
            )
    return None


# ---------------------------------------------------------------------------
# Parsing of JSON-like input (types and shapes; the rules above do the rest)

_MACHINE_KEYS = {"name", "description", "bodies", "elements", "rotors"}
_ROTOR_KEYS = {
    "body",
    "axis",
    "speed_rpm",
    "tied_to",
    "unbalance_kg_m",
    "unbalance_point",
    "orders",
}
_BODY_KEYS = {"name", "mass", "inertia", "position"}
_ELEMENT_KEYS = {"name", "body_a", "point_a", "body_b", "point_b", "stiffness", "damping"}


class _Parser:
    def __init__(self) -> None:
        self.issues: list[Issue] = []

    def fail(self, path: str, rule: str) -> None:
        self.issues.append(Issue(path, rule))

    def mapping(self, value: Any, path: str, allowed: set[str], required: Iterable[str]) -> bool:
        if not isinstance(value, Mapping):
            self.fail(path, "must be an object")
            return False
        ok = True
        for key in value:
            if key not in allowed:
                self.fail(f"{path}.{key}" if path else str(key), "unknown field")
                ok = False
        for key in required:
            if key not in value:
                self.fail(f"{path}.{key}" if path else key, "required")
                ok = False
        return ok

    def number(self, value: Any, path: str) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(path, "must be a number")
            return math.nan
        try:
            result = float(value)
        except OverflowError:
            result = math.inf
        if not math.isfinite(result):
            self.fail(path, "must be a finite number")
        return result

    def array(self, value: Any, shape: tuple[int, ...], path: str) -> FloatArray:
        if _plain_numbers(value, shape):  # fast path for well-formed input
            return np.array(value, dtype=float)
        out = np.full(shape, np.nan)
        what = "3×3 matrix" if len(shape) == 2 else f"vector of {shape[0]} numbers"
        if not isinstance(value, list | tuple) or len(value) != shape[0]:
            self.fail(path, f"must be a {what}")
            return out
        if len(shape) == 1:
            for j, v in enumerate(value):
                out[j] = self.number(v, f"{path}[{j}]")
            return out
        for i, row in enumerate(value):
            if not isinstance(row, list | tuple) or len(row) != shape[1]:
                self.fail(f"{path}[{i}]", f"must be a vector of {shape[1]} numbers")
                continue
            for j, v in enumerate(row):
                out[i, j] = self.number(v, f"{path}[{i}][{j}]")
        return out

    def string(self, value: Any, path: str) -> str:
        if not isinstance(value, str):
            self.fail(path, "must be a string")
            return ""
        return value


def _is_number(v: Any) -> bool:
    return (type(v) is float and math.isfinite(v)) or (type(v) is int and abs(v) < 2**1023)


def _plain_numbers(value: Any, shape: tuple[int, ...]) -> bool:
    if type(value) is not list or len(value) != shape[0]:
        return False
    if len(shape) == 1:
        return all(_is_number(v) for v in value)
    return all(type(r) is list and len(r) == shape[1] and all(map(_is_number, r)) for r in value)


def _parse_machine(data: Any) -> Machine:
    ps = _Parser()
    if not ps.mapping(data, "", _MACHINE_KEYS, ("name", "bodies")):
        raise ModelError(ps.issues)
    name = ps.string(data["name"], "name")
    description = ps.string(data.get("description", ""), "description")
    bodies: list[Body] = []
    raw_bodies = data["bodies"]
    if not isinstance(raw_bodies, list):
        ps.fail("bodies", "must be a list")
        raw_bodies = []
    for i, rb in enumerate(raw_bodies):
        p = f"bodies[{i}]"
        if not ps.mapping(rb, p, _BODY_KEYS, ("name", "mass", "inertia")):
            continue
        bodies.append(
            Body(
                name=ps.string(rb["name"], f"{p}.name"),
                mass=ps.number(rb["mass"], f"{p}.mass"),
                inertia=ps.array(rb["inertia"], (3, 3), f"{p}.inertia"),
                position=ps.array(rb.get("position", [0.0, 0.0, 0.0]), (3,), f"{p}.position"),
            )
        )
    positions = {b.name: b.position for b in bodies}
    elements: list[Element] = []
    raw_elements = data.get("elements", [])
    if not isinstance(raw_elements, list):
        ps.fail("elements", "must be a list")
        raw_elements = []
    for i, re_ in enumerate(raw_elements):
        p = f"elements[{i}]"
        required = ["name", "body_a", "point_a", "stiffness", "damping"]
        if isinstance(re_, Mapping) and re_.get("body_b") is not None:
            required.append("point_b")
        if not ps.mapping(re_, p, _ELEMENT_KEYS, required):
            continue
        body_a = ps.string(re_["body_a"], f"{p}.body_a")
        body_b = re_.get("body_b")
        if body_b is not None:
            body_b = ps.string(body_b, f"{p}.body_b")
        point_a = ps.array(re_["point_a"], (3,), f"{p}.point_a")
        if "point_b" in re_:
            point_b = ps.array(re_["point_b"], (3,), f"{p}.point_b")
        else:  # ground point defaults to where point_a sits at rest
            point_b = positions.get(body_a, np.zeros(3)) + point_a
        elements.append(
            Element(
                name=ps.string(re_["name"], f"{p}.name"),
                body_a=body_a,
                point_a=point_a,
                body_b=body_b,
                point_b=point_b,
                stiffness=ps.array(re_["stiffness"], (3,), f"{p}.stiffness"),
                damping=ps.array(re_["damping"], (3,), f"{p}.damping"),
            )
        )
    rotors = [
        r
        for i, rr in enumerate(_as_list(ps, data.get("rotors", []), "rotors"))
        if (r := _parse_rotor(ps, rr, f"rotors[{i}]")) is not None
    ]
    if ps.issues:
        raise ModelError(ps.issues)
    return Machine(
        name=name,
        bodies=tuple(bodies),
        elements=tuple(elements),
        description=description,
        rotors=tuple(rotors),
    )


def _as_list(ps: _Parser, value: Any, path: str) -> list[Any]:
    if not isinstance(value, list):
        ps.fail(path, "must be a list")
        return []
    return value


def _parse_rotor(ps: _Parser, rr: Any, p: str) -> Rotor | None:
    if not ps.mapping(rr, p, _ROTOR_KEYS, ("body",)):
        return None
    if ("speed_rpm" in rr) == ("tied_to" in rr):
        ps.fail(p, "needs either speed_rpm {min, max, nominal} or tied_to {body, ratio}")
        return None
    lo = hi = nom = 0.0
    tied, ratio = None, 1.0
    if "speed_rpm" in rr:
        sp = rr["speed_rpm"]
        if ps.mapping(sp, f"{p}.speed_rpm", {"min", "max", "nominal"}, ("min", "max", "nominal")):
            lo = ps.number(sp["min"], f"{p}.speed_rpm.min")
            hi = ps.number(sp["max"], f"{p}.speed_rpm.max")
            nom = ps.number(sp["nominal"], f"{p}.speed_rpm.nominal")
    else:
        td = rr["tied_to"]
        if ps.mapping(td, f"{p}.tied_to", {"body", "ratio"}, ("body", "ratio")):
            tied = ps.string(td["body"], f"{p}.tied_to.body")
            ratio = ps.number(td["ratio"], f"{p}.tied_to.ratio")
    orders = [
        ps.number(o, f"{p}.orders[{j}]")
        for j, o in enumerate(_as_list(ps, rr.get("orders", [1.0]), f"{p}.orders"))
    ]
    return Rotor(
        body=ps.string(rr["body"], f"{p}.body"),
        axis=ps.array(rr.get("axis", [0.0, 0.0, 1.0]), (3,), f"{p}.axis"),
        speed_rpm_min=lo,
        speed_rpm_max=hi,
        speed_rpm_nominal=nom,
        unbalance_kg_m=ps.number(rr.get("unbalance_kg_m", 0.0), f"{p}.unbalance_kg_m"),
        unbalance_point=ps.array(
            rr.get("unbalance_point", [0.0, 0.0, 0.0]), (3,), f"{p}.unbalance_point"
        ),
        orders=tuple(orders),
        tied_to=tied,
        ratio=ratio,
    )
