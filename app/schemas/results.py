"""Typed responses: the core's results (modal, response, operating, comparison, trend,
identification) as models made from its dataclasses (:mod:`.derive`), and the responses the
services shape themselves (health, presets, standards, charts)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from app.dynamics.campbell import CampbellResult
from app.dynamics.diff import Change
from app.dynamics.frf import FrfResult
from app.dynamics.harmonic import HarmonicResult
from app.dynamics.identify import IdentificationReport, ModalComparison
from app.dynamics.modal import DampedMode, ModalDocument, Mode
from app.dynamics.response import ResponseDocument
from app.dynamics.trend import Trend
from app.dynamics.unbalance import UnbalanceResult
from app.dynamics.zones import Nominal, Zone, ZonesResult

from .derive import response_model


class _Out(BaseModel):
    model_config = ConfigDict(extra="forbid")


class HealthOut(_Out):
    status: Literal["ok", "degraded", "error"] = Field(
        description="ok; degraded: the job queue is down (analyses that need no job still "
        "answer) or the database's disk was found full; error: the database is down (503)"
    )
    database: Literal["ok", "full", "error"] = Field(
        description="full: a write found its disk full within the last minute (reads work)"
    )
    jobs: Literal["ok", "error"] = Field(description="the job backend (Redis when set)")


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


class CompareSide(_Out):
    kind: Literal["baseline", "snapshot"]
    id: int | None = Field(None, description="the snapshot's id")
    revision: int | None = Field(None, description="the baseline's revision")
    label: str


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


# ------------------------------------------------------------------ the core's results
# Each a model made from the core's dataclass (nested results first, so that the names the
# document has always shown are the ones its parts keep).

DefinitionChange = response_model(Change, "DefinitionChange")
ModeOut = response_model(Mode, "ModeOut")
DampedModeOut = response_model(DampedMode, "DampedModeOut")
ModalResultOut = response_model(ModalDocument, "ModalResultOut")
ResponseResultOut = response_model(ResponseDocument, "ResponseResultOut")
HarmonicResultOut = response_model(HarmonicResult, "HarmonicResultOut")
FrfResultOut = response_model(FrfResult, "FrfResultOut")
UnbalanceResultOut = response_model(UnbalanceResult, "UnbalanceResultOut")
ZoneOut = response_model(Zone, "ZoneOut")
NominalOut = response_model(Nominal, "NominalOut")
ZonesResultOut = response_model(ZonesResult, "ZonesResultOut")
CampbellResultOut = response_model(CampbellResult, "CampbellResultOut")
ModalShiftOut = response_model(ModalComparison, "ModalShiftOut")
CompareOut = response_model(
    ModalComparison,
    "CompareOut",
    "Snapshot a against b (or its baseline revision): elastic modes paired by the "
    "mass-weighted MAC.",
    a=(CompareSide, Field(description="the reference")),
    b=(CompareSide, Field(description="what is compared with it")),
)
TrendOut = response_model(Trend, "TrendOut")
IdentificationOut = response_model(
    IdentificationReport,
    "IdentificationOut",
    "The identification report (see docs/numerics.md, Technical state): the core's report, "
    "the revision and who ran it, and what was stored.",
    revision=(int, Field(description="the revision identified")),
    identified_by=(str, Field(description="who ran it: 'NAME (key N)'")),
    snapshot=(int | None, Field(None, description="the snapshot whose data were used")),
    saved_snapshot=(int | None, Field(None, description="the snapshot save_as stored")),
    saved_flagged=(
        bool | None,
        Field(None, description="that snapshot is flagged as doubtful"),
    ),
)
