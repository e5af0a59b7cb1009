"""/api/analysis: analyses of a machine given inline; nothing is stored."""

from __future__ import annotations

from fastapi import APIRouter, Response

from app.schemas import InlineModalRequest, InlineResponseRequest, ModalResultOut, ResponseResultOut
from app.services import analysis

from .common import errors
from .deps import SettingsDep, json_text
from .security import VIEWER

router = APIRouter(prefix="/api/analysis", tags=["analysis"])


@router.post(
    "/modal",
    response_model=ModalResultOut,
    responses=errors(413, 422, 503),
    summary="Modal analysis of an inline machine",
    dependencies=[VIEWER],
)
def modal(request: InlineModalRequest, settings: SettingsDep) -> Response:
    return json_text(analysis.inline_modal(settings, request))


@router.post(
    "/response",
    response_model=ResponseResultOut,
    responses=errors(413, 422, 503),
    summary="Free damped response of an inline machine",
    dependencies=[VIEWER],
)
def response(request: InlineResponseRequest, settings: SettingsDep) -> Response:
    return json_text(analysis.inline_response(settings, request))
