"""Uploaded measurements of a snapshot and the modal estimate (EMA) from its FRFs."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from app.dynamics.definition import FiniteFloat
from app.dynamics.ema.document import EmaDocument

from .derive import response_model


class MeasurementOut(BaseModel):
    """One stored file: FRFs (``frf``) or running records (``running``)."""

    id: int
    snapshot_id: int
    kind: Literal["frf", "running"] = Field(
        description="frf: FRFs (UFF58 type 4, CSV, or H1 of force/response records); "
        "running: time records taken with the machine running"
    )
    filename: str
    file_format: Literal["uff", "csv"]
    summary: dict[str, Any] = Field(
        description="frf: frf_kind, responses, references (channels such as '11+X'), "
        "lines, f_max_hz, df_hz, coherence(_min); running: records [{channel, quantity, "
        "dt_s, samples, reference, average}], speed_rpm"
    )
    created_at: datetime
    created_by: str | None = Field(None, description="who uploaded it: 'NAME (key N)'")


class ModalEstimateRequest(BaseModel):
    """Band and highest LSCF order of the modal estimate; defaults from the data."""

    model_config = ConfigDict(extra="forbid")

    f_min_hz: FiniteFloat | None = Field(
        None,
        gt=0,
        le=1e6,
        description="lowest frequency fitted, Hz (default max(2 Hz, the data's first line))",
    )
    f_max_hz: FiniteFloat | None = Field(
        None,
        gt=0,
        le=1e6,
        description="highest frequency fitted, Hz (default min(150 Hz, 0.95 × the last line))",
    )
    max_order: int | None = Field(
        None,
        ge=4,
        le=100,
        description="up to max(16 × references, max_order) poles per band (pLSCF orders 1 … "
        "max(16, ⌈max_order / references⌉); default 40)",
    )
    shapes: bool = Field(True, description="store the mode shapes at the measured channels")
    frequency_error: FiniteFloat | None = Field(
        None,
        gt=0,
        lt=1,
        description="one relative standard deviation for every frequency stored (default: "
        "the estimate's own per-mode values)",
    )


ModalEstimateOut = response_model(
    EmaDocument,
    "ModalEstimateOut",
    "The estimate, stored with the snapshot; its modes are the snapshot's measured data.",
    chart=(dict[str, Any], Field(description="the stabilisation diagram, a Plotly figure")),
    measured=(
        dict[str, Any],
        Field(
            description="the measured data stored with the snapshot (frequencies, damping "
            "ratios, per-mode frequency_error, damping_error and mac_error, shape_points "
            "and mode_shapes)"
        ),
    ),
    estimated_by=(str | None, Field(None, description="who ran it: 'NAME (key N)'")),
)
