"""Printable reports: /machines/{id}/report and /snapshots/{id}/report (HTML for print)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse

from app.services import report

from .common import MachineId, SnapshotId, errors
from .deps import VIEWER, SessionDep, SessionFactoryDep, SettingsDep

router = APIRouter(tags=["reports"])

_HTML: dict[int | str, dict[str, Any]] = {
    200: {"content": {"text/html": {}}, "description": "the report, HTML with a print style"}
}


def _page(request: Request, content: dict[str, object]) -> HTMLResponse:
    html = report.render(content, request.app.state.assets.versioned)
    return HTMLResponse(html, headers={"Cache-Control": "no-store"})


@router.get(
    "/machines/{machine_id}/report",
    response_class=HTMLResponse,
    response_model=None,
    responses=_HTML | errors(404, 503),
    summary="Printable report of a machine: definition, modes, operating verdicts, "
    "its newest snapshot against the baseline, identification (print: Save as PDF)",
    dependencies=[VIEWER],
)
def machine_report(
    machine_id: MachineId,
    request: Request,
    session: SessionDep,
    settings: SettingsDep,
    factory: SessionFactoryDep,
) -> HTMLResponse:
    return _page(request, report.build(session, settings, factory, machine_id))


@router.get(
    "/snapshots/{snapshot_id}/report",
    response_class=HTMLResponse,
    response_model=None,
    responses=_HTML | errors(404, 503),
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
    factory: SessionFactoryDep,
) -> HTMLResponse:
    return _page(request, report.build(session, settings, factory, 0, snapshot_id))
