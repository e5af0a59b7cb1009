"""Operating conditions: harmonic, FRF, unbalance, resonance zones, Campbell (stored and
inline), and their Plotly charts."""

# no `from __future__ import annotations`: the route factory sets real annotations
from typing import Any

from fastapi import APIRouter, Response
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel

from app.schemas import (
    CampbellRequest,
    CampbellResultOut,
    FrfRequest,
    FrfResultOut,
    HarmonicRequest,
    HarmonicResultOut,
    InlineCampbellRequest,
    InlineFrfRequest,
    InlineHarmonicRequest,
    InlineUnbalanceRequest,
    InlineZonesRequest,
    PlotlyFigure,
    UnbalanceRequest,
    UnbalanceResultOut,
    ZonesRequest,
    ZonesResultOut,
)
from app.services import operating

from .common import MachineId, errors
from .deps import VIEWER, SessionDep, SettingsDep, ViewerOffer, json_text
from .jobs import ACCEPTED, accepted, answer
from .probes import off_loop

router = APIRouter(tags=["operating conditions"])
E = errors(404, 413, 422, 503)


def _add(
    kind: operating.Kind,
    stored_model: type[BaseModel],
    inline_model: type[BaseModel],
    out: type[BaseModel],
    summary: str,
) -> None:
    """The stored (cached) and the inline endpoint of one analysis."""

    def stored(
        machine_id: MachineId,
        request: Any,
        session: SessionDep,
        settings: SettingsDep,
        offer: ViewerOffer,
    ) -> Response:
        return answer(operating.stored(session, settings, machine_id, kind, request, offer))

    def inline(request: Any, settings: SettingsDep, offer: ViewerOffer) -> Response:
        return answer(operating.inline(settings, kind, request, offer))

    # FastAPI takes the body model from the annotation
    stored.__annotations__["request"] = stored_model
    inline.__annotations__["request"] = inline_model
    name = kind.replace("-", "_")
    stored.__name__, inline.__name__ = name, f"inline_{name}"
    router.post(
        f"/api/machines/{{machine_id}}/{kind}",
        dependencies=[VIEWER],
        response_model=out,
        responses={**E, **ACCEPTED},
        summary=summary,
    )(stored)
    router.post(
        f"/api/analysis/{kind}",
        dependencies=[VIEWER],
        response_model=out,
        responses={**E, **ACCEPTED},
        summary=f"{summary}, inline machine",
    )(inline)


_add(
    "harmonic",
    HarmonicRequest,
    InlineHarmonicRequest,
    HarmonicResultOut,
    "Steady-state response to harmonic loads",
)
_add("frf", FrfRequest, InlineFrfRequest, FrfResultOut, "Frequency response function")
_add(
    "unbalance",
    UnbalanceRequest,
    InlineUnbalanceRequest,
    UnbalanceResultOut,
    "Unbalance response over speed, with vibration severity",
)
_add(
    "resonance-zones",
    ZonesRequest,
    InlineZonesRequest,
    ZonesResultOut,
    "Resonance zones over speed and a verdict on the nominal speed",
)
_add(
    "campbell",
    CampbellRequest,
    InlineCampbellRequest,
    CampbellResultOut,
    "Campbell diagram with gyroscopic coupling",
)


async def _chart(
    kind: operating.ChartKind,
    machine_id: int,
    request: BaseModel,
    session: SessionDep,
    settings: SettingsDep,
    offer: ViewerOffer,
) -> Response:
    """A cached chart is one indexed read on a probe thread (off the event loop); a miss
    draws in a worker thread, or becomes a job (202) when asked for or costly."""
    look = await off_loop(operating.lookup_chart, session, settings, machine_id, kind, request)
    if look.hit is not None:
        return json_text(look.hit)
    job = await run_in_threadpool(
        operating.chart_job, session, settings, look, kind, request, offer
    )
    if job is not None:
        return accepted(job)
    return json_text(
        await run_in_threadpool(operating.draw_chart, session, settings, look, kind, request)
    )


@router.post(
    "/api/machines/{machine_id}/charts/frf",
    response_model=PlotlyFigure,
    responses={**E, **ACCEPTED},
    summary="FRF Bode chart",
    dependencies=[VIEWER],
)
async def chart_frf(
    machine_id: MachineId,
    request: FrfRequest,
    session: SessionDep,
    settings: SettingsDep,
    offer: ViewerOffer,
) -> Response:
    return await _chart("frf", machine_id, request, session, settings, offer)


@router.post(
    "/api/machines/{machine_id}/charts/unbalance",
    response_model=PlotlyFigure,
    responses={**E, **ACCEPTED},
    summary="Unbalance response against speed, resonance zones shaded",
    dependencies=[VIEWER],
)
async def chart_unbalance(
    machine_id: MachineId,
    request: UnbalanceRequest,
    session: SessionDep,
    settings: SettingsDep,
    offer: ViewerOffer,
) -> Response:
    return await _chart("unbalance", machine_id, request, session, settings, offer)


@router.post(
    "/api/machines/{machine_id}/charts/campbell",
    response_model=PlotlyFigure,
    responses={**E, **ACCEPTED},
    summary="Campbell diagram with order lines and critical speeds",
    dependencies=[VIEWER],
)
async def chart_campbell(
    machine_id: MachineId,
    request: CampbellRequest,
    session: SessionDep,
    settings: SettingsDep,
    offer: ViewerOffer,
) -> Response:
    return await _chart("campbell", machine_id, request, session, settings, offer)
