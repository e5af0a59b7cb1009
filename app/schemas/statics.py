"""Requests and responses of the static deflection and the forces into the floor (the
responses: models made from the core's results, :mod:`.derive`)."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

from app.dynamics.static import (
    GRAVITY_MAX,
    STANDARD_GRAVITY,
    StaticBody,
    StaticElement,
    StaticResult,
)
from app.dynamics.transmitted import TransmittedElement, TransmittedResult

from .derive import response_model
from .machine import FiniteFloat, StrictInt

Acceleration = Annotated[FiniteFloat, Field(ge=-GRAVITY_MAX, le=GRAVITY_MAX)]


class StaticRequest(BaseModel):
    """Static deflection of a stored machine under gravity (its current revision, or
    revision)."""

    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"examples": [{"gravity_m_s2": list(STANDARD_GRAVITY)}]}
    )

    gravity_m_s2: Annotated[list[Acceleration], Field(min_length=3, max_length=3)] = Field(
        default_factory=lambda: list(STANDARD_GRAVITY),
        description="gravity [gx, gy, gz] in reference axes, m/s² (default standard gravity "
        "down z)",
    )
    revision: StrictInt | None = Field(
        None, ge=1, le=2**62, description="revision number; default current"
    )


# ------------------------------------------------------------------ the core's results
# Models made from the core's dataclasses (nested results first: their names are the ones
# the documents have always shown).

StaticBodyOut = response_model(StaticBody, "StaticBodyOut")
StaticElementOut = response_model(StaticElement, "StaticElementOut")
StaticResultOut = response_model(
    StaticResult, "StaticResultOut", "Static equilibrium C q = f under the bodies' weights."
)
TransmittedElementOut = response_model(TransmittedElement, "TransmittedElementOut")
TransmittedResultOut = response_model(
    TransmittedResult,
    "TransmittedResultOut",
    "Forces into the floor over the drive's speed range, from the rotors' unbalance.",
)
