"""The machine definition of the API: the core's single definition
(`app.dynamics.definition`), re-exported. Pydantic checks the structure; the physical rules
(mass > 0, inertia positive definite, names known and unique, …) are the core's, whose
errors the API reports with the same field paths.
"""

from __future__ import annotations

from typing import Any

from app.dynamics import preset_dict
from app.dynamics.definition import (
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
    TiedTo,
    Vector3,
)

FD3_EXAMPLE: dict[str, Any] = preset_dict("fd3")

__all__ = [
    "FD3_EXAMPLE",
    "NAME_MAX",
    "BodyDefinition",
    "ElementDefinition",
    "FiniteFloat",
    "MachineDefinition",
    "Matrix3",
    "Name",
    "RotorDefinition",
    "SpeedRange",
    "StrictInt",
    "TiedTo",
    "Vector3",
]
