"""/api/health: liveness, the database and the job queue. Public, so it says ok or not
and nothing else (no version, no error text)."""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from typing import Literal

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

from app.db.session import ping
from app.errors import Unavailable
from app.schemas import HealthOut

from .errors import disk_recently_full
from .probes import off_loop

log = logging.getLogger("app")
router = APIRouter(prefix="/api", tags=["health"])

#: How long a probe may take before its part reads "error", s
PROBE_TIMEOUT_S = 3.0
Part = Literal["ok", "full", "error"]


async def _probe(what: str, call: Callable[..., object], *args: object) -> Part:
    """Run ``call`` on the probes' own threads (not the event loop, not the analyses'
    pool), bounded by PROBE_TIMEOUT_S: "ok", or "error" when it raised or hung."""
    try:
        await asyncio.wait_for(off_loop(call, *args), PROBE_TIMEOUT_S)
    except (Exception, TimeoutError):
        log.warning("health: %s unavailable", what, exc_info=True)
        return "error"
    return "ok"


def _database(request: Request) -> None:
    with request.app.state.session_factory() as session:
        ping(session)


def _jobs(request: Request) -> None:
    try:
        request.app.state.jobs.ping()
    except Unavailable as err:
        raise RuntimeError(err.message) from None


@router.get(
    "/health",
    summary="Service, database and job-queue status",
    response_model=HealthOut,
    responses={503: {"description": "the database is unreachable", "model": HealthOut}},
)
async def health(request: Request) -> JSONResponse:
    database, jobs = await asyncio.gather(
        _probe("the database", _database, request), _probe("the job queue", _jobs, request)
    )
    if database == "ok" and disk_recently_full(request.app.state):
        database = "full"  # reads work; the last write found the disk full
    degraded = jobs == "error" or database == "full"
    status = "error" if database == "error" else "degraded" if degraded else "ok"
    body = {"status": status, "database": database, "jobs": jobs}
    return JSONResponse(body, status_code=503 if database == "error" else 200)
