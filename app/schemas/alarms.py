"""Running vibration, alarm limits, machine status, the fleet and webhooks (pydantic v2)."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from app.dynamics.running import RunningDocument

from .derive import response_model

Status = Literal["ok", "warning", "alarm"]
LimitKind = Literal["severity", "factor", "mode_shift"]


class RunningResultOut(response_model(RunningDocument)):  # type: ignore[misc]
    """The running analysis as stored and answered: the core's document
    (:class:`app.dynamics.running.RunningDocument`)."""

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
    identified_at: datetime | None = Field(
        description="the date of the latest identified snapshot (None: never identified, "
        "so an empty worn_elements says nothing)"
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
