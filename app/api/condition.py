"""Technical state: compare snapshots, trends, measured data, identification."""

from __future__ import annotations

import json
from datetime import datetime
from typing import Annotated, Any

from fastapi import APIRouter, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from pydantic_core import PydanticCustomError

from app.dynamics import ModelError
from app.schemas import CompareOut, IdentificationOut, IdentifyRequest, SnapshotOut, TrendOut
from app.schemas.machine import bounded_json
from app.services import condition, identification, snapshots
from app.services.compute import dumps
from app.services.measured import parse_measured_csv
from app.services.offer import Accepted

from .common import MachineId, SnapshotId, errors, no_constant
from .deps import (
    ENGINEER,
    VIEWER,
    ActorDep,
    EngineerOffer,
    SessionDep,
    SessionFactoryDep,
    SettingsDep,
    json_text,
)
from .jobs import ACCEPTED, accepted
from .machines import snapshot_detail

router = APIRouter(tags=["technical state"])


SnapshotQuery = Annotated[int, Query(ge=1, le=2**62, description="snapshot id")]


@router.get(
    "/api/machines/{machine_id}/snapshots/compare",
    response_model=CompareOut,
    responses=errors(404, 422, 503),
    summary="Compare snapshot a with b (or with its baseline): modes paired by MAC",
    dependencies=[VIEWER],
)
def compare(
    machine_id: MachineId,
    a: SnapshotQuery,
    session: SessionDep,
    settings: SettingsDep,
    b: Annotated[int | None, Query(ge=1, le=2**62, description="omitted: the baseline")] = None,
) -> dict[str, Any]:
    return condition.compare(session, settings, machine_id, a, b)


@router.get(
    "/api/machines/{machine_id}/trend",
    response_model=TrendOut,
    responses=errors(404, 422, 503),
    summary="Each snapshot's modes, tracked by MAC against the baseline, by date",
    dependencies=[VIEWER],
)
def trend(machine_id: MachineId, session: SessionDep, settings: SettingsDep) -> dict[str, Any]:
    return condition.trend(session, settings, machine_id)


@router.post(
    "/api/machines/{machine_id}/identify",
    response_model=IdentificationOut,
    responses={**errors(404, 413, 422, 503), **ACCEPTED},
    summary="Identify element stiffness/damping factors from measured frequencies",
    dependencies=[ENGINEER],
)
def identify(
    machine_id: MachineId,
    request: IdentifyRequest,
    session: SessionDep,
    settings: SettingsDep,
    factory: SessionFactoryDep,
    actor: ActorDep,
    offer: EngineerOffer,
) -> Response:
    result = identification.identify_or_submit(
        session, settings, factory, machine_id, request, actor, offer
    )
    return accepted(result) if isinstance(result, Accepted) else json_text(dumps(result))


@router.put(
    "/api/snapshots/{snapshot_id}/measured",
    response_model=SnapshotOut,
    responses=errors(404, 409, 413, 422),
    summary="Store measured data with a snapshot: JSON, or CSV (text/csv); "
    "replacing stored data needs overwrite=true",
    openapi_extra={
        "requestBody": {
            "content": {
                "application/json": {
                    "schema": {"type": "object"},
                    "example": {"frequencies_hz": [4.5, 4.52, 10.9]},
                },
                "text/csv": {
                    "schema": {"type": "string"},
                    "example": "frequency_hz,damping_ratio\n4.5,0.018\n4.52,0.014\n",
                },
            },
            "required": True,
        }
    },
    dependencies=[ENGINEER],
)
async def put_measured(
    snapshot_id: SnapshotId,
    request: Request,
    session: SessionDep,
    settings: SettingsDep,
    factory: SessionFactoryDep,
    actor: ActorDep,
    overwrite: Annotated[
        bool, Query(description="replace measured data already stored (else 409)")
    ] = False,
    measured_at: Annotated[
        datetime | None, Query(description="when the data were measured; default taken_at")
    ] = None,
) -> SnapshotOut:
    raw = await request.body()
    ctype = request.headers.get("content-type", "").split(";")[0].strip().lower()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ModelError.single("body", "must be UTF-8 text") from None
    if ctype == "text/csv":
        measured = parse_measured_csv(text)
    else:
        try:
            measured = json.loads(text, parse_constant=no_constant)
        except (json.JSONDecodeError, RecursionError, ValueError):
            raise ModelError.single(
                "body", "invalid JSON, NaN or Infinity (or send text/csv)"
            ) from None
    try:
        bounded_json(measured)
    except PydanticCustomError as err:
        raise ModelError.single("body", str(err)) from None
    row = await run_in_threadpool(
        snapshots.store_measured,
        session,
        settings,
        factory,
        snapshot_id,
        measured,
        actor,
        measured_at,
        overwrite,
    )
    return snapshot_detail(row)
