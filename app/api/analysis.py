"""/api/analysis: analyses of a machine given inline; nothing is stored."""

from __future__ import annotations

from fastapi import APIRouter, Response

from app.schemas import InlineModalRequest, InlineResponseRequest, ModalResultOut, ResponseResultOut
from app.services import analysis

from .common import errors
from .deps import VIEWER, SettingsDep, ViewerOffer
from .jobs import ACCEPTED, answer

router = APIRouter(prefix="/api/analysis", tags=["analysis"])


@router.post(
    "/modal",
    response_model=ModalResultOut,
    responses={**errors(413, 422, 503), **ACCEPTED},
    summary="Modal analysis of an inline machine",
    dependencies=[VIEWER],
)
def modal(request: InlineModalRequest, settings: SettingsDep, offer: ViewerOffer) -> Response:
    return answer(analysis.inline_modal(settings, request, offer))


@router.post(
    "/response",
    response_model=ResponseResultOut,
    responses={**errors(413, 422, 503), **ACCEPTED},
    summary="Free damped response of an inline machine",
    dependencies=[VIEWER],
)
def response(request: InlineResponseRequest, settings: SettingsDep, offer: ViewerOffer) -> Response:
    return answer(analysis.inline_response(settings, request, offer))
