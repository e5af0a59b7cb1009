"""The machine definition of the API: the core's single definition
(`app.dynamics.definition`), re-exported. Pydantic checks the structure; the physical rules
(mass > 0, inertia positive definite, names known and unique, …) are the core's, whose
errors the API reports with the same field paths.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import AfterValidator, Strict
from pydantic_core import PydanticCustomError

from app.dynamics import preset_dict
from app.dynamics.definition import (
    LIST_MAX,
    NAME_MAX,
    BodyDefinition,
    ElementDefinition,
    FiniteFloat,
    MachineDefinition,
    Matrix3,
    Name,
    RotorDefinition,
    SpeedRange,
    StrictInt,
    Text,
    TiedTo,
    Vector3,
    clean_text,
)

FD3_EXAMPLE: dict[str, Any] = preset_dict("fd3")

#: Free JSON (measured data): nesting depth and number of values.
JSON_MAX_DEPTH = 16
JSON_MAX_VALUES = 200_000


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
            clean_text(item)
        elif isinstance(item, dict):
            for k, v in item.items():
                clean_text(str(k))
                stack.append((v, depth + 1))
        elif isinstance(item, list):
            stack.extend((v, depth + 1) for v in item)
    return value


StrictBool = Annotated[bool, Strict()]
FreeJson = Annotated[Any, AfterValidator(bounded_json)]

__all__ = [
    "FD3_EXAMPLE",
    "JSON_MAX_DEPTH",
    "JSON_MAX_VALUES",
    "LIST_MAX",
    "NAME_MAX",
    "BodyDefinition",
    "ElementDefinition",
    "FiniteFloat",
    "FreeJson",
    "MachineDefinition",
    "Matrix3",
    "Name",
    "RotorDefinition",
    "SpeedRange",
    "StrictBool",
    "StrictInt",
    "Text",
    "TiedTo",
    "Vector3",
    "bounded_json",
]
