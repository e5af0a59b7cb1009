"""Uploaded measurements of a snapshot and the modal estimate (EMA) from its FRFs."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from app.dynamics.definition import FiniteFloat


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


class EstimatedMode(BaseModel):
    frequency_hz: float = Field(description="natural frequency |p|/2π, Hz")
    damping_ratio: float = Field(description="−Re p/|p|")
    model_mode: int = Field(description="the model's damped mode it is paired with (1-based)")
    model_frequency_hz: float = Field(description="that mode's natural frequency, Hz")
    mac_model: float = Field(description="MAC with the model's shape at the measured channels")
    order: int = Field(description="the pLSCF model order (number of poles) it was taken from")
    frequency_error: float = Field(description="relative standard deviation of frequency_hz")
    damping_error: float = Field(description="relative standard deviation of damping_ratio")
    mac_error: float = Field(description="1 − MAC that the noise leaves on the shape")
    shape_real: list[float] = Field(description="shape at the response channels, real part")
    shape_imag: list[float] = Field(description="imaginary part (unit norm overall)")


class Stabilisation(BaseModel):
    order: list[int]
    frequency_hz: list[float]
    damping_ratio: list[float]
    stable: list[bool] = Field(
        description="stable against the order below: frequency, damping and participation MAC"
    )


class ModalEstimateOut(BaseModel):
    """The estimate, stored with the snapshot; its modes are the snapshot's measured data."""

    band_hz: list[float]
    modes: list[EstimatedMode]
    responses: list[str] = Field(description="response channels, e.g. '11+X'")
    references: list[str] = Field(description="reference (hammer) channels")
    reconstruction_error: list[list[float]] = Field(
        description="‖H − H_fit‖/‖H‖ in the band, per response (rows) × reference"
    )
    mac: list[list[float]] = Field(
        description="MAC of each estimated mode (rows) with each model damped mode"
    )
    warnings: list[str] = Field(
        default_factory=list,
        description="model modes in the band that no pole matched: merged close pairs "
        "(the references do not separate them) or modes not found",
    )
    stabilisation: Stabilisation
    chart: dict[str, Any] = Field(description="the stabilisation diagram, a Plotly figure")
    measured: dict[str, Any] = Field(
        description="the measured data stored with the snapshot (frequencies, damping "
        "ratios, per-mode frequency_error, damping_error and mac_error, shape_points and "
        "mode_shapes)"
    )
    estimated_by: str | None = None
