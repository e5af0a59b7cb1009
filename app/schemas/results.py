"""Typed responses of the condition, identification, health, preset and chart endpoints
(the modal and operating results are in `api.py`)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from app.dynamics.identify import NOT_MATCHED_MAC

NUMBER = (
    "the mode number: the modal analysis numbers the undamped modes of the machine at rest "
    "1, 2, … by ascending frequency, rigid-body modes included (first, marked rigid_body); "
    "every other result carries the number of the mode of the same shape (MAC), so one "
    "physical mode has one number in every table and chart"
)


class _Out(BaseModel):
    model_config = ConfigDict(extra="forbid")


class HealthOut(_Out):
    status: Literal["ok", "error"]
    database: Literal["ok", "error"]


class PlotlyFigure(BaseModel):
    """A Plotly figure as JSON (plotly.js `Plotly.react(div, data, layout)`)."""

    model_config = ConfigDict(extra="allow")

    data: list[dict[str, Any]] = Field(description="the traces")
    layout: dict[str, Any] = Field(description="axes, title, shapes, annotations")
    frames: list[dict[str, Any]] | None = Field(None, description="animation frames, if any")


class PresetSummary(_Out):
    name: str = Field(description="the preset's name in /api/presets/{name}")
    machine: str = Field(description="the machine's name in its definition")
    description: str


class StandardOut(_Out):
    """One vibration severity standard (overall velocity RMS 10–1000 Hz, mm/s)."""

    key: str = Field(description="the value of `standard` in /unbalance and running uploads")
    label: str = Field(description="the standard's name shown to people")
    default: bool = Field(description="true for the standard used when none is given")
    zone_limits_mm_s: tuple[float, float, float] = Field(
        description="zone boundaries A/B, B/C, C/D, velocity RMS in mm/s (zone A: new "
        "machine, B: unrestricted operation, C: restricted, D: damaging)"
    )


class ModePair(_Out):
    """One elastic mode of a paired with one of b by the mass-weighted MAC."""

    number: int = Field(description=f"{NUMBER}; here the number in a (the reference)")
    mode_a: int = Field(description="the mode's number in a")
    mode_b: int = Field(description="the number of its partner in b (b's own numbering)")
    mac: float = Field(description="mass-weighted MAC of the pair, 0–1")
    uncertain: bool = Field(description="a weak pairing: MAC below uncertain_below")
    frequency_a_hz: float
    frequency_b_hz: float
    shift_hz: float = Field(description="f_b − f_a, Hz")
    shift_percent: float = Field(description="100 (f_b − f_a)/f_a, %")
    damping_ratio_a: float | None = Field(description="ζ of the mode's own damped root in a")
    damping_ratio_b: float | None
    damping_ratio_change: float | None = Field(description="ζ_b − ζ_a")
    dominant_dof_a: str
    dominant_dof_b: str


class ModalShiftOut(_Out):
    """Elastic modes of two states paired by the mass-weighted MAC (Hungarian)."""

    modes_a: list[int] = Field(description="numbers of a's elastic modes (rows of mac)")
    modes_b: list[int] = Field(description="numbers of b's elastic modes (columns of mac)")
    mac: list[list[float]] = Field(description="(modes_a × modes_b) mass-weighted MAC")
    pairs: list[ModePair]
    uncertain_below: float = Field(description="pairs with a MAC below this are uncertain")
    verdict: str = Field(description="the comparison in one plain sentence")
    action: str = Field(description="what to do about it")


class CompareSide(_Out):
    kind: Literal["baseline", "snapshot"]
    id: int | None = Field(None, description="the snapshot's id")
    revision: int | None = Field(None, description="the baseline's revision")
    label: str


class CompareOut(ModalShiftOut):
    """Snapshot a against b (or its baseline revision)."""

    a: CompareSide
    b: CompareSide


class TrendMode(_Out):
    baseline_mode: int = Field(description=f"{NUMBER}; the baseline's number of this mode")
    frequency_hz: float
    damping_ratio: float | None
    mac: float = Field(description="MAC with the baseline mode")
    shift_percent: float


class TrendSnapshot(_Out):
    id: int
    label: str
    taken_at: str = Field(description="ISO 8601")
    revision: int
    modes: list[TrendMode]
    note: str | None = Field(None, description="why the snapshot has no tracked modes")


class BaselineMode(_Out):
    mode: int = Field(description=NUMBER)
    frequency_hz: float
    damping_ratio: float | None
    dominant_dof: str


class TrendBaseline(_Out):
    revision: int
    modes: list[BaselineMode]


class TrendOut(_Out):
    """Each snapshot's modes, tracked by MAC against the current revision's baseline."""

    baseline: TrendBaseline
    snapshots: list[TrendSnapshot]


Status = Literal["identifiable", "not identifiable", "not determined", "at bound"]


class GroupResult(_Out):
    group: str
    elements: list[str]
    stiffness_factor: float = Field(description="identified factor, × the definition's")
    stiffness_std: float | None = Field(description="σ where the fit is linear there")
    stiffness_interval: list[float] = Field(description="95 % profile-likelihood interval")
    stiffness_status: Status
    damping_factor: float | None = None
    damping_std: float | None = None
    damping_interval: list[float] | None = None
    damping_status: Status | None = None
    verdict: str = Field(description="the group's result in words")
    confounded_with: list[str] = Field(description="groups the data cannot tell it apart from")
    stiffness_reason: str = Field(
        "", description="why the stiffness factor is no confident answer ('': it is)"
    )
    damping_reason: str | None = Field(
        None, description="why the damping factor is no confident answer ('': it is)"
    )
    plain: str = Field(description="the group's state in plain words")
    action: str = Field(description="what to do about the group")


class GoodnessOfFit(_Out):
    chi2: float
    dof: int
    p_value: float | None
    acceptable: bool
    text: str
    worst_hz: list[float] = Field(
        default_factory=list,
        description="a rejected fit: the measured modes (Hz) with the largest shares of χ²",
    )


class Residual(_Out):
    measured_hz: float
    model_hz: float = Field(description="the identified model's frequency of this mode, Hz")
    baseline_hz: float = Field(description="the baseline's frequency of the same shape, Hz")
    number: int = Field(description=f"{NUMBER}; the baseline's number of this mode")
    model_mode: int = Field(description="its position in the identified model's modes")
    residual_percent: float
    chi2: float = Field(0.0, description="this mode's share of χ² (frequency, damping, shape)")


class NotMatched(_Out):
    measured_hz: float
    best_mac: float = Field(description="its shape's best MAC with any model mode")


class IdentificationOut(_Out):
    """The identification report (see docs/numerics.md, Technical state)."""

    groups: list[GroupResult]
    identifiable: bool
    condition_number: float | None
    confounded: list[list[str]]
    goodness_of_fit: GoodnessOfFit
    at_bound: list[str]
    not_determined: list[str]
    measure_next: list[str] = Field(description="what to measure next, in plain words")
    residuals: list[Residual]
    rms_residual_percent: float
    cost: float
    evaluations: int
    method: str
    frequency_error: float | list[float] = Field(
        description="relative σ of the frequencies: one for all modes or one per mode"
    )
    damping_fitted: bool
    not_matched: list[NotMatched] = Field(
        default_factory=list,
        description="measured modes whose shapes match no model mode (MAC below "
        f"{NOT_MATCHED_MAC:g} with every one): neither paired nor fitted",
    )
    verdict: str = Field(description="the identification in plain words")
    action: str = Field(description="the recommended action")
    condition: dict[str, dict[str, float]] = Field(
        description="the identified state as a snapshot condition {element: {stiffness, damping}}"
    )
    revision: int
    identified_by: str
    snapshot: int | None = Field(None, description="the snapshot whose data were used")
    saved_snapshot: int | None = Field(None, description="the snapshot save_as stored")
    saved_flagged: bool | None = Field(None, description="that snapshot is flagged as doubtful")


class JsonSchemaDocument(BaseModel):
    """A JSON Schema (draft 2020-12) of an object, as pydantic writes it."""

    model_config = ConfigDict(extra="allow", populate_by_name=True)

    title: str
    type: Literal["object"]
    description: str | None = None
    properties: dict[str, dict[str, Any]] = Field(description="one schema per field")
    required: list[str]
    defs: dict[str, dict[str, Any]] = Field(
        default_factory=dict, alias="$defs", description="the nested definitions"
    )
