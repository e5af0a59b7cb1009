"""Running vibration, alarm limits, machine status, the fleet and webhooks (pydantic v2)."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

Status = Literal["ok", "warning", "alarm"]
LimitKind = Literal["severity", "factor", "mode_shift"]


class OrderPeakOut(BaseModel):
    rotor: str = Field(description="the rotor's body")
    order: float = Field(description="× the rotor's speed (1 unbalance, z a z-knife cutter)")
    frequency_hz: float
    velocity_mm_s: float = Field(description="velocity amplitude (peak), mm/s")
    phase_deg: float | None = Field(
        description="phase against the same order at the reference channel, deg (None: "
        "no reference given)"
    )


class ChannelOut(BaseModel):
    channel: str = Field(
        description="node and UFF direction, e.g. 12+X; 12+X#2 for the 2nd record of a "
        "channel recorded more than once (each record is kept apart)"
    )
    node: int
    direction: int = Field(description="UFF direction code ±1..±3 (±X, ±Y, ±Z)")
    body: str
    point: list[float] = Field(description="body frame, m")
    label: str | None = None
    velocity_rms_mm_s: float = Field(description="overall RMS velocity in the band, mm/s")
    zone: Literal["A", "B", "C", "D"]
    peaks: list[OrderPeakOut]


class UnbalanceOut(BaseModel):
    rotor: str
    frequency_hz: float = Field(description="the rotor's 1×, Hz")
    model_unbalance_kg_m: float = Field(description="the definition's unbalance, kg·m")
    ratio: float = Field(description="measured 1× / the model's response to that unbalance")
    unbalance_kg_m: float = Field(description="estimated actual unbalance U, kg·m")
    eccentricity_m: float = Field(description="e = U / rotor mass, m")
    g_mm_s: float = Field(description="e Ω, mm/s (ISO 21940-11)")
    grade: str = Field(description="the smallest ISO 21940-11 grade holding it, e.g. G6.3")
    fit: float = Field(description="relative residual of the 1× ratio fit over the channels")
    channels: list[OneByOneOut] = Field(description="measured 1× beside the model's, per channel")


class OneByOneOut(BaseModel):
    channel: str
    measured_mm_s: float = Field(description="measured 1× velocity amplitude, mm/s")
    model_mm_s: float = Field(description="the model's 1× from the definition's unbalance, mm/s")
    measured_phase_deg: float
    model_phase_deg: float


class SpectrumOut(BaseModel):
    frequency_hz: list[float] = Field(description="lines up to the band's upper edge, Hz")
    velocity_rms_mm_s: dict[str, list[float]] = Field(
        description="per channel, the RMS velocity of each line √(PSD·Δf), mm/s"
    )


SpeedSource = Literal["given", "tachometer", "estimated", "unknown"]


class RunningResultOut(BaseModel):
    speed_rpm: float | None = Field(
        description="the drive's speed, rpm; null: unknown (see speed_message): severity "
        "only, no order peaks and no unbalance estimate"
    )
    speed_estimated: bool = Field(description="true: estimated from the 1× lines")
    speed_source: SpeedSource = Field(
        description="given (speed_rpm sent: wins), tachometer (an rpm record: wins over an "
        "estimate), estimated (the rotors' 1× lines within ±10 % of the nominal speed) or "
        "unknown (no estimate stood)"
    )
    speed_uncertainty_rpm: float | None = Field(
        None,
        description="standard uncertainty of speed_rpm, rpm: the tachometer's standard "
        "deviation, or the estimate's Cramér–Rao bound; null for a given speed (exact)",
    )
    speed_peak_to_floor: float | None = Field(
        None,
        description="an estimate's peak of summed 1× power over the search window's median "
        "(it stands from 25 up); null when not estimated",
    )
    speed_message: str | None = Field(
        None, description="why the speed is unknown ('speed unknown: give speed_rpm …')"
    )
    rotor_speeds_rpm: dict[str, float]
    standard: str
    band_hz: list[float]
    zone_limits_mm_s: list[float] = Field(description="A/B, B/C, C/D boundaries, mm/s RMS")
    worst_zone: Literal["A", "B", "C", "D"]
    worst_channel: str
    channels: list[ChannelOut]
    unbalance: list[UnbalanceOut]
    spectrum: SpectrumOut

    @model_validator(mode="before")
    @classmethod
    def _stored_before_speed_source(cls, data: Any) -> Any:
        """Results stored before speed_source existed: given or estimated, by the flag."""
        if isinstance(data, dict) and "speed_source" not in data:
            data = dict(data, speed_source="estimated" if data.get("speed_estimated") else "given")
        return data


class RunningOut(BaseModel):
    id: int
    snapshot_id: int
    machine_id: int
    taken_at: datetime = Field(description="the snapshot's date")
    files: list[str]
    created_at: datetime
    created_by: str | None
    result: RunningResultOut


class RunningSummary(BaseModel):
    id: int
    snapshot_id: int
    taken_at: datetime
    speed_rpm: float | None = Field(description="the drive's speed, rpm; null: unknown")
    worst_zone: str
    worst_velocity_rms_mm_s: float
    files: list[str]


class LimitIn(BaseModel):
    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {"kind": "severity", "target": "*", "warning": 1.8, "alarm": 4.5},
                {"kind": "factor", "target": "isolators", "warning": 0.85, "alarm": 0.75},
                {"kind": "mode_shift", "target": "7", "warning": 3, "alarm": 8},
            ]
        },
    )
    kind: LimitKind = Field(
        description="severity: overall RMS velocity at a channel, mm/s, alarms at or above; "
        "factor: identified stiffness factor of an element group, alarms at or below; "
        "mode_shift: |frequency shift| of a tracked baseline mode against the baseline, %, "
        "alarms at or above"
    )
    target: str = Field(
        min_length=1,
        max_length=200,
        description="severity: a channel (12+X), a node (12) or * (every channel); factor: "
        "a group name (isolators) or *; mode_shift: a baseline mode number or *",
    )
    warning: float = Field(description="the warning threshold (units of the kind)")
    alarm: float = Field(description="the alarm threshold (units of the kind)")


class LimitOut(LimitIn):
    model_config = ConfigDict(extra="forbid")
    id: int
    machine_id: int
    created_at: datetime
    created_by: str | None
    default: bool = Field(False, description="true: an ISO default, not stored")


class Reason(BaseModel):
    level: Status
    kind: str
    target: str
    value: float
    limit: float
    text: str = Field(description="the reason in plain words")


class StatusOut(BaseModel):
    machine_id: int
    status: Status
    reasons: list[Reason]
    updated_at: datetime


class FleetRow(BaseModel):
    id: int
    name: str
    status: Status
    reasons: list[Reason]
    last_measurement_at: datetime | None = Field(
        description="the latest snapshot with running records, measured data or an "
        "identification (None: never measured)"
    )
    worst_zone: Literal["A", "B", "C", "D"] | None = Field(
        description="worst severity zone of the latest running records"
    )
    worst_velocity_rms_mm_s: float | None
    worn_elements: list[str] = Field(
        description="groups the latest identification finds worn: identifiable, the whole "
        "95 % interval below 0.95 of the stiffness when new; e.g. 'isolator 70 %'"
    )


class WebhookIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    url: str = Field(min_length=8, max_length=2000, description="http(s) URL to POST to")
    machine_id: int | None = Field(
        None, ge=1, le=2**62, description="one machine, or None: every machine"
    )
    secret: str | None = Field(
        None,
        min_length=16,
        max_length=200,
        description="HMAC-SHA256 key (default: 32 random bytes, hex); shown only on creation",
    )


class WebhookOut(BaseModel):
    id: int
    url: str
    machine_id: int | None
    created_at: datetime
    created_by: str | None


class WebhookCreated(WebhookOut):
    secret: str = Field(description="the signing secret: shown once")


class DeliveryOut(BaseModel):
    id: int
    webhook_id: int
    event_id: str
    machine_id: int
    attempt: int = Field(description="1-based attempt number of this event to this hook")
    status_code: int | None = Field(description="the receiver's HTTP status (None: no answer)")
    ok: bool
    error: str
    at: datetime
    body: str = Field(description="the JSON body sent (signed as is)")


UnbalanceOut.model_rebuild()
