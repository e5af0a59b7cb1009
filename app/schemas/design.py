"""Requests and responses of the design studies: isolator selection and tolerance."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from app.dynamics.isolators import GENERATIONS, POPULATION
from app.dynamics.severity import DEFAULT_STANDARD
from app.dynamics.tolerance import MAX_SAMPLES, MAX_TOLERANCE

from .api import StandardKey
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


class _Result(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ModeSpreadOut(_Result):
    number: int = Field(description="mode number (the modal analysis's: rigid modes first)")
    f_hz_p5: float = Field(description="5th percentile of the undamped natural frequency, Hz")
    f_hz_p50: float = Field(description="median, Hz")
    f_hz_p95: float = Field(description="95th percentile, Hz")


class ToleranceOut(_Result):
    """The tolerance study's probabilities and the modes' spread."""

    samples: int
    seed: int | None
    correlated: bool
    tolerances: dict[str, float]
    criterion: str = Field(description="the zone criterion: half-power band or ±margin")
    standard: str
    nominal_rpm: float = Field(description="the drive's nominal speed, rpm")
    p_in_zone: float = Field(
        description="share of the samples whose nominal speed lies in a resonance zone (an "
        "order's excitation inside a damped root's band there)"
    )
    p_zone: dict[str, float] = Field(
        description="share per severity zone A–D of the largest velocity RMS at the "
        "measurement points at nominal"
    )
    p_error: float = Field(
        description="conservative 95 % sampling half-width of a probability, 1.96·√(¼/n)"
    )
    modes: list[ModeSpreadOut]
    verdict: str


class IsolatorDesignOut(_Result):
    """A design (feasible or the best compromise), before and after."""

    factors: dict[str, float] = Field(description="stiffness factor per group")
    damping_factors: dict[str, float] = Field(description="damping factor per group (tuned)")
    groups: dict[str, list[str]]
    feasible: bool = Field(description="every constraint holds by the exact check")
    nominal_margin_before: float = Field(
        description="smallest |f_e − f_n|/f_n at the nominal speed over the damped roots and "
        "orders, as defined"
    )
    nominal_margin: float = Field(description="the same of the design")
    zones_before: int = Field(description="resonance zones at ±margin in the range, as defined")
    zones_after: int = Field(description="the same of the design")
    zones_clear: bool = Field(
        description="the exact resonance zones at ±margin: none in the range (scope range) "
        "or none holding the nominal speed (scope nominal)"
    )
    severity_before_mm_s: float = Field(description="largest velocity RMS at nominal, mm/s")
    severity_after_mm_s: float
    floor_force_before_n: float | None = Field(
        description="floor total at nominal (transmitted forces' convention), N"
    )
    floor_force_after_n: float | None
    static_deflection_before_m: float = Field(description="largest element sag, m")
    static_deflection_max_m: float = Field(description="largest element sag of the design, m")
    margin: float
    scope: str
    objective: str
    stiffness_factor_range: list[float]
    binding: str = Field(
        description="when not feasible: 'margin', 'static deflection', 'static deflection "
        "against margin' or 'exact zones'"
    )
    evaluations: int = Field(
        description=f"model evaluations of the search (differential evolution, population "
        f"{POPULATION} per factor, at most {GENERATIONS} generations, then SLSQP)"
    )
    definition: dict[str, Any] = Field(
        description="the machine with the factors applied: PUT it to save as a revision"
    )
    verdict: str
