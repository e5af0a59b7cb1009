"""Design studies of stored machines: isolator selection and tolerance."""

# no `from __future__ import annotations`: the route factory sets real annotations
from typing import Any

from fastapi import APIRouter, Response
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel

from app.schemas import PlotlyFigure
from app.schemas.design import (
    IsolatorDesignOut,
    IsolatorDesignRequest,
    ToleranceOut,
    ToleranceRequest,
)
from app.services import design

from .common import MachineId, errors
from .deps import VIEWER, SessionDep, SettingsDep, ViewerOffer, json_text
from .jobs import ACCEPTED, answer

router = APIRouter(prefix="/api/machines", tags=["design"])


def _add(kind: design.Kind, model: type[BaseModel], out: type[BaseModel], summary: str) -> None:
    """POST /api/machines/{id}/<kind>: validate, run the study's service, answer."""

    def route(
        machine_id: MachineId,
        request: Any,
        session: SessionDep,
        settings: SettingsDep,
        offer: ViewerOffer,
    ) -> Response:
        return answer(design.study(session, settings, machine_id, kind, request, offer))

    route.__annotations__["request"] = model  # FastAPI takes the body model from it
    route.__name__ = kind.replace("-", "_")
    router.post(
        f"/{{machine_id}}/{kind}",
        response_model=out,
        responses={**errors(404, 413, 422, 503), **ACCEPTED},
        summary=summary,
        dependencies=[VIEWER],
    )(route)


_add(
    "isolator-design",
    IsolatorDesignRequest,
    IsolatorDesignOut,
    "Isolator selection: factors that keep the modes out of resonance",
)
_add(
    "tolerance",
    ToleranceRequest,
    ToleranceOut,
    "Tolerance study: the chance of resonance when stiffnesses scatter",
)


@router.post(
    "/{machine_id}/charts/isolator-design",
    response_model=PlotlyFigure,
    responses=errors(404, 413, 422, 503),
    summary="Campbell diagram of an isolator design, before and after",
    dependencies=[VIEWER],
)
async def chart_isolator_design(
    machine_id: MachineId,
    request: IsolatorDesignRequest,
    session: SessionDep,
    settings: SettingsDep,
) -> Response:
    text = await run_in_threadpool(design.design_chart, session, settings, machine_id, request)
    return json_text(text)
