"""Operating conditions: harmonic, FRF, unbalance, resonance zones, Campbell (stored and
inline), and their Plotly charts."""

from __future__ import annotations

from fastapi import APIRouter, Response
from fastapi.concurrency import run_in_threadpool

from app import charts
from app.schemas import (
    CampbellRequest,
    FrfRequest,
    HarmonicRequest,
    InlineCampbellRequest,
    InlineFrfRequest,
    InlineHarmonicRequest,
    InlineUnbalanceRequest,
    InlineZonesRequest,
    UnbalanceRequest,
    ZonesRequest,
)
from app.services import operating

from .common import MachineId, errors
from .deps import SessionDep, SettingsDep, json_text

router = APIRouter(tags=["operating conditions"])
E = errors(404, 413, 422)


@router.post(
    "/api/machines/{machine_id}/harmonic",
    responses=E,
    summary="Steady-state response to harmonic loads",
)
def harmonic(
    machine_id: MachineId, request: HarmonicRequest, session: SessionDep, settings: SettingsDep
) -> Response:
    return json_text(operating.stored(session, settings, machine_id, "harmonic", request))


@router.post("/api/machines/{machine_id}/frf", responses=E, summary="Frequency response function")
def frf(
    machine_id: MachineId, request: FrfRequest, session: SessionDep, settings: SettingsDep
) -> Response:
    return json_text(operating.stored(session, settings, machine_id, "frf", request))


@router.post(
    "/api/machines/{machine_id}/unbalance",
    responses=E,
    summary="Unbalance response over speed, with vibration severity",
)
def unbalance(
    machine_id: MachineId, request: UnbalanceRequest, session: SessionDep, settings: SettingsDep
) -> Response:
    return json_text(operating.stored(session, settings, machine_id, "unbalance", request))


@router.post(
    "/api/machines/{machine_id}/resonance-zones",
    responses=E,
    summary="Resonance zones over speed and a verdict on the nominal speed",
)
def zones(
    machine_id: MachineId, request: ZonesRequest, session: SessionDep, settings: SettingsDep
) -> Response:
    return json_text(operating.stored(session, settings, machine_id, "resonance-zones", request))


@router.post(
    "/api/machines/{machine_id}/campbell",
    responses=E,
    summary="Campbell diagram with gyroscopic coupling",
)
def campbell(
    machine_id: MachineId, request: CampbellRequest, session: SessionDep, settings: SettingsDep
) -> Response:
    return json_text(operating.stored(session, settings, machine_id, "campbell", request))


@router.post("/api/analysis/harmonic", responses=E, summary="Harmonic response, inline machine")
def inline_harmonic(request: InlineHarmonicRequest, settings: SettingsDep) -> Response:
    return json_text(operating.inline(settings, "harmonic", request))


@router.post("/api/analysis/frf", responses=E, summary="FRF, inline machine")
def inline_frf(request: InlineFrfRequest, settings: SettingsDep) -> Response:
    return json_text(operating.inline(settings, "frf", request))


@router.post("/api/analysis/unbalance", responses=E, summary="Unbalance response, inline machine")
def inline_unbalance(request: InlineUnbalanceRequest, settings: SettingsDep) -> Response:
    return json_text(operating.inline(settings, "unbalance", request))


@router.post("/api/analysis/resonance-zones", responses=E, summary="Resonance zones, inline")
def inline_zones(request: InlineZonesRequest, settings: SettingsDep) -> Response:
    return json_text(operating.inline(settings, "resonance-zones", request))


@router.post("/api/analysis/campbell", responses=E, summary="Campbell diagram, inline machine")
def inline_campbell(request: InlineCampbellRequest, settings: SettingsDep) -> Response:
    return json_text(operating.inline(settings, "campbell", request))


@router.post("/api/machines/{machine_id}/charts/frf", responses=E, summary="FRF Bode chart")
async def chart_frf(
    machine_id: MachineId, request: FrfRequest, session: SessionDep, settings: SettingsDep
) -> Response:
    data, name = await run_in_threadpool(
        operating.stored_dict, session, settings, machine_id, "frf", request
    )
    return json_text(str(charts.bode_figure(data, name).to_json()))


@router.post(
    "/api/machines/{machine_id}/charts/unbalance",
    responses=E,
    summary="Unbalance response against speed, resonance zones shaded",
)
async def chart_unbalance(
    machine_id: MachineId, request: UnbalanceRequest, session: SessionDep, settings: SettingsDep
) -> Response:
    data, name = await run_in_threadpool(
        operating.stored_dict, session, settings, machine_id, "unbalance", request
    )
    zones, _ = await run_in_threadpool(
        operating.stored_dict,
        session,
        settings,
        machine_id,
        "resonance-zones",
        ZonesRequest(revision=request.revision),
    )
    return json_text(str(charts.unbalance_figure(data, zones, name).to_json()))


@router.post(
    "/api/machines/{machine_id}/charts/campbell",
    responses=E,
    summary="Campbell diagram with order lines and critical speeds",
)
async def chart_campbell(
    machine_id: MachineId, request: CampbellRequest, session: SessionDep, settings: SettingsDep
) -> Response:
    data, name = await run_in_threadpool(
        operating.stored_dict, session, settings, machine_id, "campbell", request
    )
    return json_text(str(charts.campbell_figure(data, name).to_json()))
