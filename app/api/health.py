"""/api/health: liveness and database reachability. Public, so it says ok or not and
nothing else (no version, no error text)."""

from __future__ import annotations

import logging

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from app.db.session import ping
from app.schemas import HealthOut

from .deps import SessionDep

log = logging.getLogger("app")
router = APIRouter(prefix="/api", tags=["health"])


@router.get(
    "/health",
    summary="Service and database status",
    response_model=HealthOut,
    responses={503: {"description": "the database is unreachable", "model": HealthOut}},
)
async def health(session: SessionDep) -> JSONResponse:
    # on the event loop, not in the thread pool: it answers while every worker thread is
    # busy (one indexed-free SELECT 1 on a pooled connection)
    try:
        ping(session)
    except Exception:  # the database is unreachable: report, do not crash
        log.warning("health: the database is unreachable", exc_info=True)
        return JSONResponse({"status": "error", "database": "error"}, status_code=503)
    return JSONResponse({"status": "ok", "database": "ok"})
