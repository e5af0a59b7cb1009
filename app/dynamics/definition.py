"""The machine format, defined once: pydantic models of the JSON definition.

These models are the single source of the format. The core parses with them
(:meth:`app.dynamics.Machine.from_dict`), the REST API uses them as its request schema,
the browser editor builds its columns from their JSON Schema (``label`` and ``unit`` of
each field), and ``docs/machine-format.md`` is generated from them
(``scripts/machine_format_doc.py``). They check the structure (types, vector lengths,
unknown fields); the physical rules (mass > 0, inertia positive definite, triangle
inequality, names known and unique, …) live in :mod:`app.dynamics.model`. SI units.
"""

from __future__ import annotations

import unicodedata
from collections.abc import Mapping, Sequence
from functools import cache
from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, Strict, ValidationError
from pydantic_core import PydanticCustomError

from .presets import preset_dict

NAME_MAX = 200
DESCRIPTION_MAX = 20_000

#: Longest lists, checked while parsing (before the items are validated): a request of
#: 660,000 empty bodies is one error, not 660,000. They bound the work of validation
#: itself, and the highest the configured limits (MAX_BODIES, MAX_ELEMENTS) can be set to
#: (a 20,000-body chain has ~60,000 elements).
LIST_MAX = {
    "bodies": 20_000,
    "elements": 100_000,
    "rotors": 100,
    "orders": 32,
    "loads": 100,
    "points": 200,
    "groups": 500,
    "group": 20_000,
    "modes": 2000,
    "dofs": 12_000,
}


#: The setting each capped list's configured limit is read from (its ceiling is LIST_MAX).
LIST_SETTING = {"bodies": "MAX_BODIES", "elements": "MAX_ELEMENTS"}


def list_cap_rule(loc: Sequence[Any], actual: Any, cap: Any) -> str:
    """The rule for a list longer than its format cap, naming the cap and its setting:
    '25000 is over the limit of 20000 (MAX_BODIES cannot be set higher)'."""
    names = [p for p in loc if isinstance(p, str)]
    setting = LIST_SETTING.get(names[-1]) if names else None
    why = f"{setting} cannot be set higher" if setting else "the machine format's cap"
    return f"{actual} is over the limit of {cap} ({why})"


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


def _clean_name(value: str) -> str:
    """NFC-normalise a name; refuse control and invisible characters (:func:`name_rule`)."""
    value = unicodedata.normalize("NFC", value)
    why = name_rule(value)
    if why:
        raise PydanticCustomError("name_characters", why)
    return value


def clean_text(value: str) -> str:
    """Free text: NFC; tabs and newlines allowed, no other control characters."""
    value = unicodedata.normalize("NFC", value)
    for ch in value:
        if ch not in "\t\n\r" and unicodedata.category(ch) in ("Cc", "Cs"):
            raise PydanticCustomError(
                "text_characters", f"must not contain control character U+{ord(ch):04X}"
            )
    return value


# strict: a number must be a JSON number (no "1.5" strings, no true/false)
FiniteFloat = Annotated[float, Strict(), Field(allow_inf_nan=False)]
StrictInt = Annotated[int, Strict()]
Vector3 = Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)]
Matrix3 = Annotated[list[Vector3], Field(min_length=3, max_length=3)]
Name = Annotated[
    str, Strict(), Field(min_length=1, max_length=NAME_MAX), AfterValidator(_clean_name)
]
Text = Annotated[str, Strict(), Field(max_length=DESCRIPTION_MAX), AfterValidator(clean_text)]


def _f(description: str, label: str, unit: str = "", *, refers: str = "", **kwargs: Any) -> Any:
    """A field with its description, a short label and its unit (for the editor and docs);
    ``refers``: the list whose item names it holds ("bodies", "rotors")."""
    extra: dict[str, Any] = {"label": label}
    if unit:
        extra["unit"] = unit
    if refers:
        extra["refers"] = refers
    extra.update(kwargs.pop("extra", {}))
    return Field(description=description, json_schema_extra=extra, **kwargs)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")

    def core_dict(self) -> dict[str, Any]:
        """The definition as sent: the fields given, none added (JSON-ready)."""
        return self.model_dump(exclude_unset=True)


class BodyDefinition(_Strict):
    """A rigid body."""

    name: Name = _f("unique; DOF labels are '<name>.x' … '<name>.rz'", "name")
    mass: FiniteFloat = _f("mass (> 0)", "mass", "kg")
    inertia: Matrix3 = _f(
        "3×3 inertia tensor about the centre of mass in axes parallel to the reference "
        "frame; symmetric, positive definite, principal moments obey the triangle inequality",
        "inertia",
        "kg·m²",
        extra={"symmetric": True},
    )
    position: Vector3 = _f(
        "centre of mass in the reference frame",
        "centre",
        "m",
        default=[0.0, 0.0, 0.0],
    )


class ElementDefinition(_Strict):
    """A linear spring-damper between a point of body_a and a point of body_b or the ground."""

    name: Name = _f("unique element name", "name")
    body_a: Name = _f("name of the first body", "body a", refers="bodies")
    point_a: Vector3 = _f(
        "attachment point in body_a's frame (origin at its centre of mass)", "point a", "m"
    )
    body_b: Name | None = _f(
        "second body; null for the ground", "body b", refers="bodies", default=None
    )
    point_b: Vector3 | None = _f(
        "attachment point in body_b's frame (required with body_b); for the ground the "
        "ground point in reference coordinates (drawing only; default: where point_a sits "
        "at rest)",
        "point b",
        "m",
        default=None,
    )
    stiffness: Vector3 = _f("[kx, ky, kz] along the reference axes (≥ 0)", "stiffness", "N/m")
    damping: Vector3 = _f("[bx, by, bz] along the reference axes (≥ 0)", "damping", "N·s/m")
    rotational_stiffness: Vector3 = _f(
        "[krx, kry, krz] about the reference axes on the relative rotation of body_a and "
        "body_b (or the ground), ≥ 0; a bushing or a coupling",
        "rot. stiffness",
        "N·m/rad",
        default=[0.0, 0.0, 0.0],
    )
    rotational_damping: Vector3 = _f(
        "[brx, bry, brz] about the reference axes on the relative rotation rate (≥ 0)",
        "rot. damping",
        "N·m·s/rad",
        default=[0.0, 0.0, 0.0],
    )
    max_static_deflection_m: FiniteFloat | None = _f(
        "largest allowed static deflection under gravity (> 0; default 10 mm, for rubber)",
        "max sag",
        "m",
        default=None,
    )


class SpeedRange(_Strict):
    """Operating speed range of a rotor."""

    min: FiniteFloat = _f("lowest operating speed (≥ 0)", "min", "rpm")
    nominal: FiniteFloat = _f("nominal speed, between min and max", "nominal", "rpm")
    max: FiniteFloat = _f("highest operating speed (> 0)", "max", "rpm")


class TiedTo(_Strict):
    """This rotor turns at ratio × another rotor's speed (a belt drive)."""

    body: Name = _f(
        "the body of the driving rotor (one with its own speed_rpm)", "body", refers="rotors"
    )
    ratio: FiniteFloat = _f("speed ratio (> 0)", "ratio")


class RotorDefinition(_Strict):
    """A spinning body: gyroscopic coupling, unbalance and excitation orders. Either
    speed_rpm or tied_to."""

    model_config = ConfigDict(json_schema_extra={"alternatives": ["speed_rpm", "tied_to"]})

    body: Name = _f("the spinning body (one rotor per body)", "body", refers="bodies")
    axis: Vector3 = _f(
        "spin axis in the body frame (non-zero; used as a unit vector)",
        "axis",
        default=[0.0, 0.0, 1.0],
    )
    speed_rpm: SpeedRange | None = _f(
        "its own speed range (or tied_to)", "speed", "rpm", default=None
    )
    tied_to: TiedTo | None = _f(
        "speed tied to another rotor (or speed_rpm)", "tied to", default=None
    )
    unbalance_kg_m: FiniteFloat = _f("unbalance m·e (≥ 0)", "unbalance", "kg·m", default=0.0)
    unbalance_point: Vector3 = _f(
        "where the unbalance sits, body frame",
        "unbalance point",
        "m",
        default=[0.0, 0.0, 0.0],
    )
    orders: list[FiniteFloat] = _f(
        "excitation orders, multiples of the rotor speed (each > 0; 1 for unbalance, z for "
        "a cutter with z knives)",
        "orders",
        "× speed",
        default=[1.0],
        max_length=LIST_MAX["orders"],
    )


class MeasurementPointDefinition(_Strict):
    """A point on a body where a sensor sits or a hammer strikes; measured directions are
    ±X/±Y/±Z of the reference axes (UFF direction codes ±1, ±2, ±3)."""

    node: StrictInt = _f(
        "the node number the analyser's files use for this point (unique, > 0)", "node"
    )
    body: Name = _f("the body the point is on", "body", refers="bodies")
    point: Vector3 = _f(
        "the point in the body's frame (origin at its centre of mass)", "point", "m"
    )
    label: Text | None = _f("what the point is, in words", "label", default=None)


def _fd3_example(schema: dict[str, Any]) -> None:
    schema["examples"] = [preset_dict("fd3")]


class MachineDefinition(_Strict):
    """A machine: rigid bodies and the spring-dampers joining them. SI units."""

    model_config = ConfigDict(json_schema_extra=_fd3_example)

    name: Name = _f("machine name, unique among stored machines", "name")
    description: Text = _f("free text", "description", default="")
    bodies: list[BodyDefinition] = _f("at least one body", "bodies", max_length=LIST_MAX["bodies"])
    elements: list[ElementDefinition] = _f(
        "spring-dampers", "elements", default=[], max_length=LIST_MAX["elements"]
    )
    rotors: list[RotorDefinition] = _f(
        "spinning bodies (operating conditions)",
        "rotors",
        default=[],
        max_length=LIST_MAX["rotors"],
    )
    measurement_points: list[MeasurementPointDefinition] = _f(
        "points with the node numbers of the analyser's files (impact tests, running records)",
        "measurement points",
        default=[],
        max_length=LIST_MAX["points"],
    )


DEFINITION_MODELS: tuple[type[BaseModel], ...] = (
    MachineDefinition,
    BodyDefinition,
    ElementDefinition,
    RotorDefinition,
    SpeedRange,
    TiedTo,
    MeasurementPointDefinition,
)


def machine_json_schema() -> dict[str, Any]:
    """The JSON Schema of a machine definition (served to the editor, used by the docs)."""
    return MachineDefinition.model_json_schema()


# ---------------------------------------------------------------------------
# Structural errors as field paths and rules


def loc_path(loc: Sequence[Any]) -> str:
    """('bodies', 1, 'inertia') → 'bodies[1].inertia'."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


@cache
def _array_fields() -> tuple[frozenset[str], frozenset[str]]:
    """Names of the 3-vector and the 3×3-matrix fields, read from the schema."""
    vectors: set[str] = set()
    matrices: set[str] = set()
    for model in DEFINITION_MODELS:
        for name, prop in model.model_json_schema()["properties"].items():
            for option in prop.get("anyOf", [prop]):
                if option.get("type") == "array" and option.get("minItems") == 3:
                    inner = option.get("items", {}).get("type")
                    (matrices if inner == "array" else vectors).add(name)
    return frozenset(vectors), frozenset(matrices)


def is_array_field(loc: Sequence[Any]) -> bool:
    """Whether ``loc`` is in a 3-vector or 3×3-matrix field (a shape, not a list cap)."""
    vectors, matrices = _array_fields()
    return any(isinstance(p, str) and (p in vectors or p in matrices) for p in loc)


def _shape_rule(loc: Sequence[Any]) -> str:
    """The rule for a list of the wrong type or length at ``loc``."""
    vectors, matrices = _array_fields()
    names = [p for p in loc if isinstance(p, str)]
    field = names[-1] if names else ""
    depth = len(loc) - 1 - max(i for i, p in enumerate(loc) if isinstance(p, str)) if names else 0
    if field in matrices:
        return "must be a 3×3 matrix" if depth == 0 else "must be a vector of 3 numbers"
    if field in vectors:
        return "must be a vector of 3 numbers"
    return "must be a list"


def _rule(err: Mapping[str, Any]) -> str:
    kind = str(err.get("type", ""))
    loc = err.get("loc", ())
    if kind == "missing":
        return "required"
    if kind == "extra_forbidden":
        return "unknown field"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return "must be an object"
    if kind == "string_type":
        return "must be a string"
    if kind == "string_too_short":
        return "must not be empty"
    if kind == "string_too_long":
        return f"must be at most {err.get('ctx', {}).get('max_length')} characters"
    if kind == "finite_number":
        return "must be a finite number"
    if kind == "float_type":
        value = err.get("input")
        # an integer too large for a float (10**400) is a number, just not a finite one
        finite_int = isinstance(value, int) and not isinstance(value, bool)
        return "must be a finite number" if finite_int else "must be a number"
    ctx = err.get("ctx") or {}
    if kind == "too_long" and "max_length" in ctx and not is_array_field(loc):
        return list_cap_rule(loc, ctx.get("actual_length"), ctx["max_length"])
    if kind in ("list_type", "too_short", "too_long"):
        return _shape_rule(loc)
    return str(err.get("msg", "invalid"))


def _matrix_prefix(loc: Sequence[Any], data: Any) -> tuple[Any, ...] | None:
    """The location of a 3×3 matrix field on ``loc`` whose value is not a list of three
    (pydantic then reports only the short rows)."""
    _, matrices = _array_fields()
    value = data
    for n, part in enumerate(loc):
        try:
            value = value[part]
        except (KeyError, IndexError, TypeError):
            return None
        if part in matrices and n < len(loc) - 1:
            ok = isinstance(value, list) and len(value) == 3
            return None if ok else tuple(loc[: n + 1])
    return None


def structure_issues(exc: ValidationError, data: Any) -> list[tuple[str, str]]:
    """(path, rule) for each structural error of the definition ``data``, in the core's
    wording."""
    out: list[tuple[str, str]] = []
    for err in exc.errors():
        loc = tuple(err.get("loc", ()))
        matrix = _matrix_prefix(loc, data)
        item = (loc_path(matrix), "must be a 3×3 matrix") if matrix else (loc_path(loc), _rule(err))
        if item not in out:
            out.append(item)
    return out
