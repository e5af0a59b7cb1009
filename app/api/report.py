"""Printable reports: /machines/{id}/report and /snapshots/{id}/report (HTML for print)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse

from app.errors import NotFound
from app.services import report

from .common import MachineId, SnapshotId, errors
from .deps import VIEWER, SessionDep, SettingsDep

router = APIRouter(tags=["reports"])

_HTML: dict[int | str, dict[str, Any]] = {
    200: {"content": {"text/html": {}}, "description": "the report, HTML with a print style"},
    404: {
        "content": {"text/html": {}},
        "description": "no such machine or snapshot: an HTML page saying which",
    },
}


def _page(request: Request, build: Callable[[], dict[str, Any]]) -> HTMLResponse:
    """The report that ``build`` gathers, or an HTML 404 page when its machine or snapshot
    does not exist (a person opened the link: a page, not JSON)."""
    versioned = request.app.state.assets.versioned
    headers = {"Cache-Control": "no-store"}
    try:
        content = build()
    except NotFound as err:
        html = report.render_not_found(request.url.path, err.message, versioned)
        return HTMLResponse(html, status_code=404, headers=headers)
    return HTMLResponse(report.render(content, versioned), headers=headers)


@router.get(
    "/machines/{machine_id}/report",
    response_class=HTMLResponse,
    response_model=None,
    responses=errors(503) | _HTML,
    summary="Printable report of a machine: definition, modes, operating verdicts, "
    "its newest snapshot against the baseline, identification (print: Save as PDF)",
    dependencies=[VIEWER],
)
def machine_report(
    machine_id: MachineId,
    request: Request,
    session: SessionDep,
    settings: SettingsDep,
) -> HTMLResponse:
    return _page(request, lambda: report.build(session, settings, machine_id))


@router.get(
    "/snapshots/{snapshot_id}/report",
    response_class=HTMLResponse,
    response_model=None,
    responses=errors(503) | _HTML,
    summary="Printable report of a snapshot: what was measured (running severity per "
    "point with its zone, the modal estimate against the model, the identification), the "
    "machine's status with its reasons, the trend of the modes that changed, and the model "
    "(print: Save as PDF, A4)",
    dependencies=[VIEWER],
)
def snapshot_report(
    snapshot_id: SnapshotId,
    request: Request,
    session: SessionDep,
    settings: SettingsDep,
) -> HTMLResponse:
    return _page(request, lambda: report.build(session, settings, 0, snapshot_id))
