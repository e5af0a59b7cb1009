"""Requests and responses of the REST API (the machine definition is in `machine.py`)."""

from __future__ import annotations

from datetime import datetime
from typing import TYPE_CHECKING, Annotated, Any, Literal, cast

from pydantic import AfterValidator, BaseModel, ConfigDict, Field
from pydantic_core import PydanticCustomError

from app.dynamics.model import PLAUSIBLE, plausible_rule
from app.dynamics.severity import DEFAULT_STANDARD, SEVERITY_LIMITS
from app.dynamics.verdicts import Context

from .machine import (
    FD3_EXAMPLE,
    LIST_MAX,
    FiniteFloat,
    FreeJson,
    MachineDefinition,
    Name,
    StrictBool,
    StrictInt,
    Text,
    Vector3,
)

if TYPE_CHECKING:  # models made at import (.derive): a type checker sees their base
    DefinitionChange = BaseModel
    ModalShiftOut = BaseModel
else:
    from .results import DefinitionChange, ModalShiftOut

_F_LO, _F_HI, _ = PLAUSIBLE["frequency_hz"]
_RPM_HI = PLAUSIBLE["speed_rpm"][1]
_X_HI = PLAUSIBLE["coordinate"][1]
_FORCE_HI = PLAUSIBLE["force"][1]


#: A frequency within the plausible range (PLAUSIBLE frequency_hz), Hz.
def _plausible_frequency(value: float) -> float:
    if not _F_LO <= value <= _F_HI:
        raise PydanticCustomError("plausible", plausible_rule("frequency_hz"))
    return value


if TYPE_CHECKING:
    StandardKey = str
else:
    #: A severity standard's key: the Literal of the core's keys (SEVERITY_STANDARDS), built
    #: from them so the OpenAPI enum cannot drift (a type checker sees a plain str).
    StandardKey = Literal[tuple(SEVERITY_LIMITS)]

Frequency = Annotated[FiniteFloat, Field(gt=0), AfterValidator(_plausible_frequency)]
Speed = Annotated[FiniteFloat, Field(ge=0, le=_RPM_HI)]
Coordinate = Annotated[FiniteFloat, Field(ge=-_X_HI, le=_X_HI)]
Point3 = Annotated[list[Coordinate], Field(min_length=3, max_length=3)]
Force = Annotated[FiniteFloat, Field(ge=-_FORCE_HI, le=_FORCE_HI)]
Force3 = Annotated[list[Force], Field(min_length=3, max_length=3)]
#: Initial displacement or velocity of one DOF (m, rad; m/s, rad/s).
InitialValue = Annotated[FiniteFloat, Field(ge=-1e6, le=1e6)]

Method = Literal["exact", "paper"]


class _Request(BaseModel):
    model_config = ConfigDict(extra="forbid")


# ---------------------------------------------------------------------------- requests

_MODAL_EXAMPLE: dict[str, Any] = {"method": "exact", "modes": 8}
_RESPONSE_EXAMPLE: dict[str, Any] = {
    "initial": {"frame.x": 0.001},
    "initial_velocity": {"spindle.rz": 10.0},
    "t_end": 2.0,
    "samples": 2001,
}


class ModalRequest(_Request):
    """Modal analysis of a stored machine."""

    model_config = ConfigDict(json_schema_extra={"examples": [_MODAL_EXAMPLE]})

    method: Method = Field("exact", description="'exact' damped modes or the paper's method")
    revision: StrictInt | None = Field(
        None, ge=1, le=2**62, description="revision number; default current"
    )
    modes: StrictInt | None = Field(None, ge=1, le=10**6, description="only the lowest K modes")


class _ResponseFields(_Request):
    initial: dict[str, InitialValue] = Field(
        default_factory=dict,
        max_length=LIST_MAX["dofs"],
        description="q(0) by DOF label, m or rad; omitted DOF are 0",
    )
    initial_velocity: dict[str, InitialValue] = Field(
        default_factory=dict,
        max_length=LIST_MAX["dofs"],
        description="q̇(0) by DOF label, m/s or rad/s",
    )
    t_end: FiniteFloat = Field(gt=0, description="end time, s")
    samples: StrictInt = Field(
        ge=2, le=10**9, description="number of uniform samples over [0, t_end]"
    )


class ResponseRequest(_ResponseFields):
    """Free damped response of a stored machine."""

    model_config = ConfigDict(json_schema_extra={"examples": [_RESPONSE_EXAMPLE]})

    revision: StrictInt | None = Field(
        None, ge=1, le=2**62, description="revision number; default current"
    )


class InlineModalRequest(_Request):
    """Modal analysis of a machine given inline; nothing is stored."""

    model_config = ConfigDict(
        json_schema_extra={"examples": [{"machine": FD3_EXAMPLE, **_MODAL_EXAMPLE}]}
    )

    machine: MachineDefinition
    method: Method = "exact"
    modes: StrictInt | None = Field(None, ge=1, le=10**6, description="only the lowest K modes")


class InlineResponseRequest(_ResponseFields):
    """Free damped response of a machine given inline; nothing is stored."""

    model_config = ConfigDict(
        json_schema_extra={"examples": [{"machine": FD3_EXAMPLE, **_RESPONSE_EXAMPLE}]}
    )

    machine: MachineDefinition


class ElementFactors(_Request):
    """Factors relative to the revision's element; a number or [fx, fy, fz]; default 1."""

    stiffness: FiniteFloat | Vector3 = Field(1.0, description="stiffness factor (≥ 0)")
    damping: FiniteFloat | Vector3 = Field(1.0, description="damping factor (≥ 0)")


class SnapshotCreate(_Request):
    """A condition snapshot: its modal results are computed and stored with it."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "label": "isolator 1 worn",
                    "taken_at": "2026-12-01T08:00:00Z",
                    "condition": {"isolator-1": {"stiffness": 0.7}},
                    "notes": "rubber cracked on the operator side",
                }
            ]
        }
    )

    label: Name = Field(description="short name of the snapshot")
    taken_at: datetime | None = Field(None, description="when the condition held; default now")
    revision: StrictInt | None = Field(
        None, ge=1, le=2**62, description="revision it applies to; default current"
    )
    condition: dict[str, ElementFactors] = Field(
        default_factory=dict,
        max_length=LIST_MAX["elements"],
        description="per-element factors, e.g. {'isolator-1': {'stiffness': 0.7}}",
    )
    notes: Text = ""
    measured: FreeJson = Field(
        None, description="optional measured data, free JSON (finite numbers, ≤ 16 levels)"
    )
    measured_at: datetime | None = Field(
        None, description="when the measured data were taken; default taken_at"
    )
    measured_csv: str | None = Field(
        None,
        max_length=1_000_000,
        description="measured data as CSV (the format of PUT …/measured), checked against "
        "the machine; instead of measured",
    )

    def condition_dict(self) -> dict[str, dict[str, Any]]:
        return {k: v.model_dump(exclude_unset=True) for k, v in self.condition.items()}

    def measured_dict(self) -> Any:
        return self.measured


class IdentifyRequest(_Request):
    """Identify element stiffness (and damping) factors from measured natural frequencies.

    The report gives per group each factor with its status (identifiable, not identifiable,
    not determined, at bound), σ where the fit is linear there and every factor the data
    move is identifiable, the 95 % profile-likelihood interval, a verdict in words; the χ²
    goodness of fit; and what to measure next."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "measured": {
                        "frequencies_hz": [4.5, 4.52, 10.9, 12.7, 20.2, 20.6],
                        "frequency_error": 0.005,
                    },
                    "save_as": "identified state",
                }
            ]
        }
    )

    snapshot: StrictInt | None = Field(
        None, ge=1, le=2**62, description="a stored snapshot whose measured data to use"
    )
    measured: Annotated[dict[str, FreeJson], Field(max_length=16)] | None = Field(
        None,
        description="frequencies_hz (Hz; the natural frequencies |p| of the measured poles "
        "when damping_ratios are given), damping_ratios?, shape_dofs? + mode_shapes?, "
        "frequency_error? (relative s.d., default 0.005), damping_error? (relative s.d., "
        "0.10), mac_error? (the 1 − MAC that noise alone leaves on a perfect model, 0.005); "
        "each error one number for all modes or a list with one per mode",
    )
    revision: StrictInt | None = Field(None, ge=1, le=2**62, description="default current")
    groups: (
        Annotated[
            dict[Name, Annotated[list[Name], Field(max_length=LIST_MAX["group"])]],
            Field(max_length=LIST_MAX["groups"]),
        ]
        | None
    ) = Field(None, description="element groups; default by name stem (isolators, bearings, …)")
    per_element: StrictBool = Field(False, description="one factor per element")
    damping: StrictBool | None = Field(None, description="fit damping too (default: if measured)")
    save_as: Name | None = Field(None, description="store the identified state as a snapshot")


# --------------------------------------------------------------------------- responses


class ErrorItem(BaseModel):
    path: str = Field(description="field path, e.g. 'bodies[1].inertia' ('' for the request)")
    rule: str = Field(description="the rule broken, in plain words")
    hint: str | None = Field(
        default=None,
        description="for the physical rules: what usually causes it and how to put it right, "
        "e.g. 'the products of inertia are too large for these moments'",
    )


class ErrorBody(BaseModel):
    """Every error: a code, one readable line, and the items behind it."""

    error: str = Field(description="validation_error, not_found, conflict, …")
    message: str = Field(description="'path: rule; …' in one line")
    detail: list[ErrorItem] = Field(default_factory=list)


class MachineSummary(BaseModel):
    id: int
    name: str
    revision: int = Field(description="current revision number")
    created_at: datetime
    updated_at: datetime


class MachineOut(MachineSummary):
    definition: dict[str, Any] = Field(description="the current definition (MachineDefinition)")
    dof_labels: list[str] = Field(
        description="the DOF labels '<body>.x' … '<body>.rz' in coordinate order"
    )


class RevisionSummary(BaseModel):
    revision: int
    name: str
    content_hash: str = Field(description="SHA-256 of the canonical definition")
    created_at: datetime
    created_by: str | None = Field(None, description="who saved it: 'NAME (key N)'")
    comment: str = Field("", description="why this revision was made (may be empty)")


class RevisionOut(RevisionSummary):
    definition: dict[str, Any]
    dof_labels: list[str] = Field(description="the DOF labels of this revision")


class RevisionSide(BaseModel):
    revision: int
    comment: str
    created_at: datetime


class RevisionDiffOut(BaseModel):
    """Revision a → b: the fields changed and the modal shift."""

    a: RevisionSide
    b: RevisionSide
    changes: list[DefinitionChange]
    modal_shift: ModalShiftOut | None = Field(
        description="elastic modes of a and b paired by mass-weighted MAC, as the snapshot "
        "comparison: modes_a, modes_b, mac, pairs (frequency shift Hz and %, damping change)"
    )
    modal_shift_note: str = Field(description="why there is no modal shift ('' if there is)")


class SnapshotSummary(BaseModel):
    id: int
    machine_id: int
    revision: int
    label: str
    taken_at: datetime
    notes: str
    created_at: datetime
    created_by: str | None = Field(None, description="who stored it: 'NAME (key N)'")


class SnapshotOut(SnapshotSummary):
    condition: dict[str, Any]
    measured: Any = None
    results: dict[str, Any] = Field(description="the modal JSON of the machine in this condition")
    identification: dict[str, Any] | None = Field(
        None, description="the last identification run on its measured data"
    )
    measured_by: str | None = Field(None, description="who stored the measured data")
    measured_at: datetime | None = Field(
        None, description="when the measured data were taken (null: no measured data)"
    )
    identified_by: str | None = Field(None, description="who ran that identification")


# ------------------------------------------------------------------ operating conditions


class PointSpec(_Request):
    """A body point (body frame, m) and, where needed, a direction (reference axes)."""

    body: Name
    point: Point3 = Field(default_factory=lambda: [0.0, 0.0, 0.0], description="m")
    direction: Literal["x", "y", "z"] | Vector3 | None = Field(
        None, description="'x', 'y', 'z' or a vector; needed for FRF input and outputs"
    )
    label: Name | None = None


class Load(_Request):
    """A harmonic force (N) at a body point and/or moment (N·m) on the body."""

    body: Name
    point: Point3 = Field(default_factory=lambda: [0.0, 0.0, 0.0], description="m")
    force: Force3 = Field(default_factory=lambda: [0.0, 0.0, 0.0], description="N")
    moment: Force3 = Field(default_factory=lambda: [0.0, 0.0, 0.0], description="N·m")
    phase_deg: Annotated[FiniteFloat, Field(ge=-1e6, le=1e6)] = 0.0


_FD3_POINT: dict[str, Any] = {"body": "spindle", "point": [0.0, 0.0, 0.15], "direction": "x"}


class HarmonicFields(_Request):
    """Steady-state response to harmonic loads at one frequency."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "frequency_hz": 50.0,
                    "loads": [{"body": "spindle", "point": [0, 0, 0.15], "force": [100, 0, 0]}],
                    "outputs": [{"body": "frame", "point": [0.3, 0.3, 0.3]}],
                }
            ]
        }
    )

    frequency_hz: Frequency = Field(description="Hz")
    loads: list[Load] = Field(min_length=1, max_length=LIST_MAX["loads"])
    outputs: list[PointSpec] = Field(min_length=1, max_length=LIST_MAX["points"])
    speed_rpm: Speed | None = Field(None, description="drive speed (gyroscopics), rpm")


class FrfFields(_Request):
    """Frequency response function from an input point/direction to output points."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "input": _FD3_POINT,
                    "outputs": [
                        _FD3_POINT,
                        {"body": "frame", "point": [0.3, 0.3, 0.3], "direction": "x"},
                    ],
                    "f_min_hz": 1.0,
                    "f_max_hz": 200.0,
                    "points": 2000,
                    "kind": "receptance",
                }
            ]
        }
    )

    input: PointSpec
    outputs: list[PointSpec] = Field(min_length=1, max_length=LIST_MAX["points"])
    f_min_hz: Frequency = 1.0
    f_max_hz: Frequency = 200.0
    points: StrictInt = Field(1000, ge=2, le=10**7)
    kind: Literal["receptance", "mobility", "accelerance"] = "receptance"
    speed_rpm: Speed | None = Field(None, description="drive speed (gyroscopics), rpm")


#: Whom an analysis's advice (``action``) is for (the core's verdicts.Context).
AdviceContext = Annotated[
    Context | None,
    Field(
        description="whom the advice (action) is for: 'design' (change the design: move "
        "a mode, a finer balance grade) or 'service' (a machine running: plan a repair); "
        "default for a stored machine: 'service' once it has measured data (running "
        "records, measured modes or an identification), else 'design'; for an inline "
        "machine: 'design'",
    ),
]


class UnbalanceFields(_Request):
    """Unbalance response over the drive's speed range at measurement points."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "points": [
                        {"body": "spindle", "point": [0, 0, 0.15], "label": "spindle nose"},
                        {"body": "frame", "point": [0.0, 0.0, 0.4], "label": "frame top"},
                    ],
                    "speeds": 200,
                    "standard": DEFAULT_STANDARD,
                }
            ]
        }
    )

    points: list[PointSpec] | None = Field(
        None, max_length=LIST_MAX["points"], description="default: every body's centre"
    )
    speeds: StrictInt = Field(200, ge=2, le=10**6)
    standard: StandardKey = Field(
        DEFAULT_STANDARD, description="severity standard (GET /api/standards lists them)"
    )
    context: AdviceContext = None


class ZonesFields(_Request):
    """Resonance zones over the drive's speed range."""

    model_config = ConfigDict(
        json_schema_extra={"examples": [{"margin_percent": None, "speeds": 400}]}
    )

    margin_percent: FiniteFloat | None = Field(
        None, gt=0, lt=100, description="default: the half-power band"
    )
    speeds: StrictInt = Field(400, ge=2, le=10**6)
    nominal_rpm: Speed | None = Field(
        None,
        description="judge this drive speed (rpm, within the drive's range) instead of the "
        "definition's nominal speed; the verdict and every nominal figure are taken there",
    )
    context: AdviceContext = None


class CampbellFields(_Request):
    """Damped natural frequencies against speed with gyroscopic coupling."""

    model_config = ConfigDict(json_schema_extra={"examples": [{"speeds": 60}]})

    speeds: StrictInt = Field(60, ge=2, le=10**6)
    max_frequency_hz: Frequency | None = None


def _example(model: type[BaseModel]) -> dict[str, Any]:
    """The first example of a request model (for the inline variant's example)."""
    extra = cast(dict[str, Any], model.model_config.get("json_schema_extra"))
    return dict(extra["examples"][0])


def _stored(doc: str) -> str:
    return f"{doc} Of a stored machine (its current revision, or revision)."


class HarmonicRequest(HarmonicFields):
    __doc__ = _stored("Steady-state response to harmonic loads at one frequency.")
    revision: StrictInt | None = Field(None, ge=1, le=2**62)


class FrfRequest(FrfFields):
    __doc__ = _stored("Frequency response function.")
    revision: StrictInt | None = Field(None, ge=1, le=2**62)


class UnbalanceRequest(UnbalanceFields):
    __doc__ = _stored("Unbalance response over speed.")
    revision: StrictInt | None = Field(None, ge=1, le=2**62)


class ZonesRequest(ZonesFields):
    __doc__ = _stored("Resonance zones over speed.")
    revision: StrictInt | None = Field(None, ge=1, le=2**62)


class CampbellRequest(CampbellFields):
    __doc__ = _stored("Campbell diagram.")
    revision: StrictInt | None = Field(None, ge=1, le=2**62)


class InlineHarmonicRequest(HarmonicFields):
    """Harmonic response of an inline machine; nothing is stored."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "machine": FD3_EXAMPLE,
                    **_example(HarmonicFields),
                }
            ]
        }
    )

    machine: MachineDefinition


class InlineFrfRequest(FrfFields):
    """FRF of an inline machine; nothing is stored."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "machine": FD3_EXAMPLE,
                    **_example(FrfFields),
                }
            ]
        }
    )

    machine: MachineDefinition


class InlineUnbalanceRequest(UnbalanceFields):
    """Unbalance response of an inline machine; nothing is stored."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "machine": FD3_EXAMPLE,
                    **_example(UnbalanceFields),
                }
            ]
        }
    )

    machine: MachineDefinition


class InlineZonesRequest(ZonesFields):
    """Resonance zones of an inline machine; nothing is stored."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "machine": FD3_EXAMPLE,
                    **_example(ZonesFields),
                }
            ]
        }
    )

    machine: MachineDefinition


class InlineCampbellRequest(CampbellFields):
    """Campbell diagram of an inline machine; nothing is stored."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "machine": FD3_EXAMPLE,
                    **_example(CampbellFields),
                }
            ]
        }
    )

    machine: MachineDefinition
