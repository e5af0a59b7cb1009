"""Running vibration: records uploaded with a snapshot, their severity and charts."""

from __future__ import annotations

import json
from typing import Annotated, Any

from fastapi import APIRouter, File, Form, Path, Query, UploadFile
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, Field
from pydantic_core import PydanticCustomError

from app.db.models import MeasurementRow, SnapshotRow
from app.dynamics import ModelError
from app.dynamics.severity import DEFAULT_STANDARD, SEVERITY_LIMITS
from app.schemas.alarms import RunningOut, RunningSummary
from app.schemas.machine import bounded_json
from app.services import running

from .common import MachineId, SnapshotId, errors, no_constant
from .deps import ENGINEER, VIEWER, ActorDep, SessionDep, SessionFactoryDep, SettingsDep
from .uploads import spooled

router = APIRouter(tags=["running vibration"])

RunningId = Annotated[int, Path(ge=1, le=2**62, description="running measurement id")]


class FigureOut(BaseModel):
    """A Plotly figure: traces and layout."""

    data: list[dict[str, Any]]
    layout: dict[str, Any] = Field(default_factory=dict)


def _figure(fig: Any) -> FigureOut:
    doc = json.loads(fig.to_json())
    return FigureOut(data=doc["data"], layout=doc["layout"])


def _file_names(row: MeasurementRow) -> list[str]:
    return [f["name"] for f in row.files or ()]


def running_out(row: MeasurementRow, snap: SnapshotRow) -> RunningOut:
    return RunningOut.model_validate(
        {
            "id": row.running_id,
            "snapshot_id": row.snapshot_id,
            "machine_id": snap.machine_id,
            "taken_at": snap.taken_at,
            "files": _file_names(row),
            "created_at": row.created_at,
            "created_by": row.created_by,
            "result": row.running_result,
        }
    )


@router.post(
    "/api/snapshots/{snapshot_id}/running",
    response_model=RunningOut,
    status_code=201,
    responses=errors(404, 413, 422, 503, 507),
    summary="Upload running-vibration records (UFF 58 type 1 or CSV): severity, orders, unbalance",
    dependencies=[ENGINEER],
)
async def upload_running(
    snapshot_id: SnapshotId,
    session: SessionDep,
    factory: SessionFactoryDep,
    settings: SettingsDep,
    actor: ActorDep,
    files: Annotated[
        list[UploadFile],
        File(
            description="UFF 58 (function type 1, ASCII or binary; units from the records' "
            "labels or dataset 164) or CSV (time_s, acc(12+X) | vel(12+X) | rpm(…) …)"
        ),
    ],
    speed_rpm: Annotated[
        float | None,
        Form(
            gt=0,
            le=1e6,
            allow_inf_nan=False,
            description="drive speed, rpm: wins over a tachometer record (rpm) and over "
            "the estimate from the rotors' 1× lines within ±10 % of the nominal speed, which "
            "stands only 25× above the noise floor and off the window's edge (else the answer "
            "says 'speed unknown: give speed_rpm' and holds severity only); see "
            "result.speed_source and speed_uncertainty_rpm",
        ),
    ] = None,
    standard: Annotated[
        str, Form(description=f"severity standard: {', '.join(SEVERITY_LIMITS)}")
    ] = DEFAULT_STANDARD,
    reference: Annotated[
        str | None,
        Form(max_length=20, description="phase reference channel, e.g. 11+X (omitted: no phases)"),
    ] = None,
    points: Annotated[
        str | None,
        Form(
            max_length=100_000,
            description="JSON [{node, body, point [x,y,z] body frame m, label?}] mapping the "
            "records' nodes to body points (omitted: the definition's measurement points, "
            "else node k = the k-th body's centre)",
        ),
    ] = None,
) -> RunningOut:
    if standard not in SEVERITY_LIMITS:
        raise ModelError.single("standard", f"must be one of {', '.join(SEVERITY_LIMITS)}")
    given = None
    if points:
        try:
            given = json.loads(points, parse_constant=no_constant)
            bounded_json(given)
        except (json.JSONDecodeError, RecursionError, ValueError, PydanticCustomError):
            raise ModelError.single("points", "invalid JSON, NaN or Infinity") from None
    async with spooled(files, "file {n}") as paths:
        got, snap = await run_in_threadpool(
            running.upload_running,
            session,
            settings,
            factory,
            snapshot_id,
            [running.Upload(name, path) for name, path in paths],
            running.RunningOptions(speed_rpm, standard, reference, given),
            actor,
        )
    return running_out(got, snap)


@router.get(
    "/api/snapshots/{snapshot_id}/running",
    response_model=list[RunningOut],
    responses=errors(404),
    summary="The running measurements of a snapshot",
    dependencies=[VIEWER],
)
def list_running(snapshot_id: SnapshotId, session: SessionDep) -> list[RunningOut]:
    return [running_out(r, t) for r, t in running.list_for_snapshot(session, snapshot_id)]


@router.get(
    "/api/running/{running_id}",
    response_model=RunningOut,
    responses=errors(404),
    summary="One running measurement with its result",
    dependencies=[VIEWER],
)
def get_running(running_id: RunningId, session: SessionDep) -> RunningOut:
    row, snap = running.get_running(session, running_id)
    return running_out(row, snap)


@router.get(
    "/api/machines/{machine_id}/running",
    response_model=list[RunningSummary],
    responses=errors(404),
    summary="Every running measurement of a machine, by snapshot date",
    dependencies=[VIEWER],
)
def machine_running(machine_id: MachineId, session: SessionDep) -> list[RunningSummary]:
    return [
        RunningSummary(
            id=r.running_id,
            snapshot_id=r.snapshot_id,
            taken_at=s.taken_at,
            speed_rpm=r.running_result["speed_rpm"],
            worst_zone=r.running_result["worst_zone"],
            worst_velocity_rms_mm_s=max(
                c["velocity_rms_mm_s"] for c in r.running_result["channels"]
            ),
            files=_file_names(r),
        )
        for r, s in running.machine_runs(session, machine_id)
    ]


ChannelQuery = Annotated[
    str | None, Query(max_length=20, description="channel, e.g. 12+X (default: the worst)")
]


@router.get(
    "/api/running/{running_id}/charts/spectrum",
    response_model=FigureOut,
    responses=errors(404, 422),
    summary="Velocity spectrum at a channel with the rotor orders marked (Plotly)",
    dependencies=[VIEWER],
)
def spectrum_chart(
    running_id: RunningId, session: SessionDep, channel: ChannelQuery = None
) -> FigureOut:
    return _figure(running.spectrum_chart(session, running_id, channel))


@router.get(
    "/api/machines/{machine_id}/charts/waterfall",
    response_model=FigureOut,
    responses=errors(404, 422),
    summary="Waterfall of a channel's velocity spectra over the machine's snapshots (Plotly)",
    dependencies=[VIEWER],
)
def waterfall_chart(
    machine_id: MachineId, session: SessionDep, channel: ChannelQuery = None
) -> FigureOut:
    return _figure(running.waterfall_chart(session, machine_id, channel))
