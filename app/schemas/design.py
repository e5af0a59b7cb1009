"""Requests and responses of the design studies: isolator selection and tolerance."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from app.dynamics.isolators import IsolatorDesign
from app.dynamics.severity import DEFAULT_STANDARD
from app.dynamics.tolerance import MAX_SAMPLES, MAX_TOLERANCE, ModeSpread, ToleranceResult

from .api import StandardKey
from .derive import response_model
from .machine import LIST_MAX, FiniteFloat, Name, StrictBool, StrictInt

Revision = Annotated[
    StrictInt | None, Field(None, ge=1, le=2**62, description="revision number; default current")
]


class _Request(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ToleranceRequest(_Request):
    """Tolerance study of a stored machine: element stiffnesses scattered uniformly within
    relative half-widths, sampled quasi-randomly (scrambled Halton)."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [{"tolerances": {"isolator": 0.2}, "correlated": True, "seed": 1}]
        }
    )

    tolerances: dict[Name, Annotated[FiniteFloat, Field(gt=0, le=MAX_TOLERANCE)]] = Field(
        min_length=1,
        max_length=LIST_MAX["groups"],
        description="relative half-width t of a uniform stiffness factor 1 ± t, by group "
        "(name stem, as identification groups the elements: 'isolator' for isolator-1…4) "
        "or element name",
    )
    correlated: StrictBool = Field(
        False, description="false: each element draws its own factor; true: one per group"
    )
    samples: StrictInt = Field(1000, ge=2, le=MAX_SAMPLES)
    seed: StrictInt | None = Field(
        None, ge=0, le=2**63 - 1, description="of the scrambling (the same seed, the same answer)"
    )
    margin_percent: FiniteFloat | None = Field(
        None, gt=0, lt=100, description="zone criterion f_n(1 ± margin); default: half-power band"
    )
    standard: StandardKey = Field(DEFAULT_STANDARD, description="severity standard")
    revision: Revision = None


class IsolatorDesignRequest(_Request):
    """Isolator selection for a stored machine: stiffness factors per group that keep the
    modes away from every order's excitation, with the least severity or floor force."""

    model_config = ConfigDict(
        json_schema_extra={"examples": [{"scope": "nominal", "margin": 0.15}]}
    )

    groups: dict[Name, Annotated[list[Name], Field(max_length=LIST_MAX["group"])]] | None = Field(
        None,
        max_length=LIST_MAX["groups"],
        description="{group: [element names]} each given one factor; default: every element, "
        "grouped by name stem as identification does",
    )
    stiffness_factor_range: list[Annotated[FiniteFloat, Field(gt=0, le=1e3)]] = Field(
        default_factory=lambda: [0.2, 5.0],
        min_length=2,
        max_length=2,
        description="[low, high] of every factor (× the definition's stiffness)",
    )
    tune_damping: StrictBool = Field(
        False, description="also search a damping factor per group in the same range"
    )
    margin: FiniteFloat = Field(
        0.15, gt=0, lt=1, description="least relative distance |f_e − f_n|/f_n of every mode"
    )
    scope: Literal["range", "nominal"] = Field(
        "range", description="the margin over the whole operating range, or at nominal only"
    )
    max_static_deflection_m: FiniteFloat | None = Field(
        None, gt=0, le=10, description="sag limit of every element, m; default: each element's"
    )
    objective: Literal["severity", "transmitted_force"] = Field(
        "severity",
        description="least largest velocity RMS at the measurement points, or least floor "
        "force, at the nominal speed",
    )
    revision: Revision = None


# ------------------------------------------------------------------ the core's results
# Models made from the core's dataclasses (:mod:`.derive`; the nested one first: its name is
# the one the documents have always shown).

ModeSpreadOut = response_model(ModeSpread, "ModeSpreadOut")
ToleranceOut = response_model(
    ToleranceResult, "ToleranceOut", "The tolerance study's probabilities and the modes' spread."
)
IsolatorDesignOut = response_model(
    IsolatorDesign,
    "IsolatorDesignOut",
    "A design (feasible or the best compromise), before and after.",
)
