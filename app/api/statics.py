"""Static deflection under gravity and forces into the floor of stored machines."""

# no `from __future__ import annotations`: FastAPI reads the annotations
from typing import Annotated

from fastapi import APIRouter, Body, Response
from fastapi.concurrency import run_in_threadpool

from app.schemas import PlotlyFigure, UnbalanceRequest
from app.schemas.statics import StaticRequest, StaticResultOut, TransmittedResultOut
from app.services import statics

from .common import MachineId, errors
from .deps import VIEWER, SessionDep, SettingsDep, ViewerOffer, json_text
from .jobs import ACCEPTED, answer

router = APIRouter(tags=["statics"])
E = errors(404, 413, 422, 503)


@router.post(
    "/api/machines/{machine_id}/static",
    dependencies=[VIEWER],
    response_model=StaticResultOut,
    responses=E,
    summary="Static deflection under gravity: displacements, element deflections and forces",
)
def static(
    machine_id: MachineId,
    session: SessionDep,
    settings: SettingsDep,
    request: Annotated[StaticRequest | None, Body()] = None,
) -> Response:
    return json_text(statics.static(session, settings, machine_id, request or StaticRequest()))


@router.post(
    "/api/machines/{machine_id}/transmitted",
    dependencies=[VIEWER],
    response_model=TransmittedResultOut,
    responses={**E, **ACCEPTED},
    summary="Forces into the floor over speed, from the unbalance, with the transmissibility",
)
def transmitted(
    machine_id: MachineId,
    request: UnbalanceRequest,
    session: SessionDep,
    settings: SettingsDep,
    offer: ViewerOffer,
) -> Response:
    return answer(statics.transmitted(session, settings, machine_id, request, offer))


@router.post(
    "/api/machines/{machine_id}/charts/transmitted",
    dependencies=[VIEWER],
    response_model=PlotlyFigure,
    responses=E,
    summary="Forces into the floor against speed, resonance zones shaded",
)
async def chart_transmitted(
    machine_id: MachineId, request: UnbalanceRequest, session: SessionDep, settings: SettingsDep
) -> Response:
    return json_text(
        await run_in_threadpool(statics.transmitted_chart, session, settings, machine_id, request)
    )
