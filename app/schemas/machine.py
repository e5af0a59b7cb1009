"""The machine definition: the core's JSON model (`app.dynamics.Machine`) as a schema.

Pydantic checks the structure (types, vector lengths, unknown fields); the physical rules
(mass > 0, inertia positive definite, names known and unique, …) are the core's, whose
errors the API reports with the same field paths.
"""

from __future__ import annotations

import math
import unicodedata
from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, Strict
from pydantic_core import PydanticCustomError

from app.dynamics import preset_dict
from app.dynamics.model import name_rule

NAME_MAX = 200

#: Longest lists, checked while parsing (before the items are validated): a request of
#: 660,000 empty bodies is one error, not 660,000. The configured limits (MAX_BODIES, …)
#: are lower and say more; these bound the work of validation itself.
LIST_MAX = {
    "bodies": 5000,
    "elements": 50_000,
    "rotors": 100,
    "orders": 32,
    "loads": 100,
    "points": 200,
    "groups": 500,
    "group": 20_000,
    "modes": 2000,
    "dofs": 12_000,
}

#: Free JSON (measured data): nesting depth and number of values.
JSON_MAX_DEPTH = 16
JSON_MAX_VALUES = 200_000


def _clean_name(value: str) -> str:
    """NFC-normalise a name; refuse control and invisible characters (the core's rule)."""
    value = unicodedata.normalize("NFC", value)
    why = name_rule(value)
    if why:
        raise PydanticCustomError("name_characters", why)
    return value


def _clean_text(value: str) -> str:
    """Free text: NFC; tabs and newlines allowed, no other control characters."""
    value = unicodedata.normalize("NFC", value)
    for ch in value:
        if ch not in "\t\n\r" and unicodedata.category(ch) in ("Cc", "Cs"):
            raise PydanticCustomError(
                "text_characters", f"must not contain control character U+{ord(ch):04X}"
            )
    return value


def bounded_json(value: Any) -> Any:
    """Free JSON within JSON_MAX_DEPTH levels and JSON_MAX_VALUES values, finite numbers
    only, and clean strings (what can be stored and sent back as JSON)."""
    stack: list[tuple[Any, int]] = [(value, 1)]
    seen = 0
    while stack:
        item, depth = stack.pop()
        seen += 1
        if seen > JSON_MAX_VALUES:
            raise PydanticCustomError("json_size", f"at most {JSON_MAX_VALUES} values")
        if depth > JSON_MAX_DEPTH:
            raise PydanticCustomError("json_depth", f"nested deeper than {JSON_MAX_DEPTH} levels")
        if isinstance(item, float) and not math.isfinite(item):
            raise PydanticCustomError("finite_number", "numbers must be finite (no NaN, Infinity)")
        if isinstance(item, str):
            _clean_text(item)
        elif isinstance(item, dict):
            for k, v in item.items():
                _clean_text(str(k))
                stack.append((v, depth + 1))
        elif isinstance(item, list):
            stack.extend((v, depth + 1) for v in item)
    return value


# strict: a number must be a JSON number (no "1.5" strings, no true/false)
FiniteFloat = Annotated[float, Strict(), Field(allow_inf_nan=False)]
StrictInt = Annotated[int, Strict()]
StrictBool = Annotated[bool, Strict()]
Vector3 = Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)]
Matrix3 = Annotated[list[Vector3], Field(min_length=3, max_length=3)]
Name = Annotated[
    str, Strict(), Field(min_length=1, max_length=NAME_MAX), AfterValidator(_clean_name)
]
Text = Annotated[str, Strict(), Field(max_length=20_000), AfterValidator(_clean_text)]
FreeJson = Annotated[Any, AfterValidator(bounded_json)]

FD3_EXAMPLE: dict[str, Any] = preset_dict("fd3")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class BodyDefinition(_Strict):
    """A rigid body."""

    name: Name = Field(description="unique; DOF labels are '<name>.x' … '<name>.rz'")
    mass: FiniteFloat = Field(description="mass, kg (> 0)")
    inertia: Matrix3 = Field(
        description="3×3 inertia tensor about the centre of mass in axes parallel to the "
        "reference frame, kg·m²; symmetric, positive definite, triangle inequality"
    )
    position: Vector3 = Field(
        default_factory=lambda: [0.0, 0.0, 0.0],
        description="centre of mass in the reference frame, m",
    )


class ElementDefinition(_Strict):
    """A linear spring-damper between a point of body_a and a point of body_b or the ground."""

    name: Name = Field(description="unique element name")
    body_a: Name = Field(description="name of the first body")
    point_a: Vector3 = Field(
        description="attachment point in body_a's frame (origin at its centre of mass), m"
    )
    body_b: Name | None = Field(None, description="second body; null for the ground")
    point_b: Vector3 | None = Field(
        None,
        description="attachment point in body_b's frame, m; for the ground the ground point "
        "in reference coordinates (drawing only; default: where point_a sits at rest)",
    )
    stiffness: Vector3 = Field(description="[kx, ky, kz] along the reference axes, N/m (≥ 0)")
    damping: Vector3 = Field(description="[bx, by, bz] along the reference axes, N·s/m (≥ 0)")


class SpeedRange(_Strict):
    """Operating speed range of a rotor, rpm."""

    min: FiniteFloat = Field(description="rpm (≥ 0)")
    max: FiniteFloat = Field(description="rpm")
    nominal: FiniteFloat = Field(description="rpm, between min and max")


class TiedTo(_Strict):
    """This rotor turns at ratio × another rotor's speed (a belt drive)."""

    body: Name = Field(description="the body of the driving rotor")
    ratio: FiniteFloat = Field(description="speed ratio (> 0)")


class RotorDefinition(_Strict):
    """A spinning body: gyroscopic coupling, unbalance and excitation orders."""

    body: Name = Field(description="the spinning body")
    axis: Vector3 = Field(
        default_factory=lambda: [0.0, 0.0, 1.0],
        description="spin axis in the body frame (unit vector)",
    )
    speed_rpm: SpeedRange | None = Field(None, description="its own speed range, or tied_to")
    tied_to: TiedTo | None = None
    unbalance_kg_m: FiniteFloat = Field(0.0, description="unbalance m·e, kg·m (≥ 0)")
    unbalance_point: Vector3 = Field(
        default_factory=lambda: [0.0, 0.0, 0.0],
        description="where the unbalance sits, body frame, m",
    )
    orders: list[FiniteFloat] = Field(
        default_factory=lambda: [1.0],
        max_length=LIST_MAX["orders"],
        description="excitation orders (× rotor speed)",
    )


class MachineDefinition(_Strict):
    """A machine: rigid bodies and the spring-dampers joining them. SI units."""

    model_config = ConfigDict(json_schema_extra={"examples": [FD3_EXAMPLE]})

    name: Name = Field(description="machine name, unique among stored machines")
    description: Text = Field("", description="free text")
    bodies: list[BodyDefinition] = Field(
        max_length=LIST_MAX["bodies"], description="at least one body"
    )
    elements: list[ElementDefinition] = Field(default_factory=list, max_length=LIST_MAX["elements"])
    rotors: list[RotorDefinition] = Field(
        default_factory=list,
        max_length=LIST_MAX["rotors"],
        description="spinning bodies (operating conditions)",
    )

    def core_dict(self) -> dict[str, Any]:
        """The definition as the core's JSON (absent optional points left to the core)."""
        return self.model_dump(exclude_none=True)
