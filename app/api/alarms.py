"""Alarm limits per machine, the machine's status, and the fleet overview."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Response
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, Field

from app.db.models import AlarmLimitRow, MachineStatusRow
from app.schemas.alarms import FleetRow, LimitIn, LimitOut, StatusOut
from app.services import alarms, fleet, status

from .common import MachineId, errors
from .deps import ENGINEER, VIEWER, ActorDep, SessionDep, SessionFactoryDep, SettingsDep

router = APIRouter(tags=["alarms and fleet"])

LimitId = Annotated[int, Path(ge=1, le=2**62, description="limit id")]


class LimitsOut(BaseModel):
    limits: list[LimitOut] = Field(description="the limits stored for this machine")
    defaults: list[LimitIn] = Field(
        description="the limits that apply where no stored limit covers a target: the ISO "
        "zone boundaries (of the latest running records' standard) for severity, and the "
        "settings' FACTOR_WARNING and FACTOR_ALARM for an identified stiffness factor"
    )


def _limit_out(row: AlarmLimitRow) -> LimitOut:
    return LimitOut(
        id=row.id,
        machine_id=row.machine_id,
        kind=row.kind,
        target=row.target,
        warning=row.warning,
        alarm=row.alarm,
        created_at=row.created_at,
        created_by=row.created_by,
    )


def _status_out(row: MachineStatusRow) -> StatusOut:
    return StatusOut.model_validate(
        {
            "machine_id": row.machine_id,
            "status": row.status,
            "reasons": row.reasons,
            "updated_at": row.updated_at,
        }
    )


@router.get(
    "/api/machines/{machine_id}/limits",
    response_model=LimitsOut,
    responses=errors(404),
    summary="The machine's alarm limits, and the ISO defaults",
    dependencies=[VIEWER],
)
def get_limits(machine_id: MachineId, session: SessionDep, settings: SettingsDep) -> LimitsOut:
    rows, defaults = alarms.limits_and_defaults(session, settings, machine_id)
    return LimitsOut(limits=[_limit_out(r) for r in rows], defaults=defaults)


@router.post(
    "/api/machines/{machine_id}/limits",
    response_model=LimitOut,
    status_code=201,
    responses=errors(404, 422),
    summary="Add an alarm limit (severity, identified factor or mode shift)",
    dependencies=[ENGINEER],
)
async def add_limit(
    machine_id: MachineId,
    body: LimitIn,
    session: SessionDep,
    settings: SettingsDep,
    factory: SessionFactoryDep,
    actor: ActorDep,
) -> LimitOut:
    row = await run_in_threadpool(
        status.add_limit, session, settings, factory, machine_id, body, actor
    )
    return _limit_out(row)


@router.put(
    "/api/machines/{machine_id}/limits/{limit_id}",
    response_model=LimitOut,
    responses=errors(404, 422),
    summary="Replace an alarm limit",
    dependencies=[ENGINEER],
)
async def put_limit(
    machine_id: MachineId,
    limit_id: LimitId,
    body: LimitIn,
    session: SessionDep,
    settings: SettingsDep,
    factory: SessionFactoryDep,
    actor: ActorDep,
) -> LimitOut:
    row = await run_in_threadpool(
        status.replace_limit, session, settings, factory, machine_id, limit_id, body, actor
    )
    return _limit_out(row)


@router.delete(
    "/api/machines/{machine_id}/limits/{limit_id}",
    status_code=204,
    responses=errors(404),
    summary="Remove an alarm limit",
    dependencies=[ENGINEER],
)
async def remove_limit(
    machine_id: MachineId,
    limit_id: LimitId,
    session: SessionDep,
    settings: SettingsDep,
    factory: SessionFactoryDep,
) -> Response:
    await run_in_threadpool(status.remove_limit, session, settings, factory, machine_id, limit_id)
    return Response(status_code=204)


@router.get(
    "/api/machines/{machine_id}/status",
    response_model=StatusOut,
    responses=errors(404),
    summary="The machine's status (ok | warning | alarm) with the reasons in words",
    dependencies=[VIEWER],
)
def get_status(machine_id: MachineId, session: SessionDep) -> StatusOut:
    """The stored status, judged when its inputs last changed: reading it writes nothing."""
    return _status_out(status.read_status(session, machine_id))


@router.get(
    "/api/fleet",
    response_model=list[FleetRow],
    summary="Every machine: status, last measurement, worst severity zone, worn elements",
    dependencies=[VIEWER],
)
def get_fleet(session: SessionDep) -> list[FleetRow]:
    """Every machine's stored status and latest data: reading it writes nothing."""
    return [FleetRow.model_validate(r) for r in fleet.fleet(session)]
