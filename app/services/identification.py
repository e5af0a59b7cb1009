"""The identification use case: identify element factors, store the report, re-judge the
machine's status (the webhooks hear of a change). The synchronous route, the identify job
and each item of the re-identify batch call :func:`identify` alike."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from app.config import Settings
from app.db.session import SessionFactory
from app.schemas import IdentifyRequest

from .condition import identification_input, run_identification
from .offer import Accepted, Offer
from .status import update_status


def identify(
    session: Session,
    settings: Settings,
    factory: SessionFactory,
    machine_id: int,
    req: IdentifyRequest,
    actor: str,
) -> dict[str, Any]:
    """The identification report (see :func:`~app.services.condition.run_identification`),
    after which the machine's status is re-evaluated: a new identification can change it."""
    report = run_identification(session, settings, machine_id, req, actor)
    update_status(session, settings, factory, machine_id)
    return report


def identify_or_submit(
    session: Session,
    settings: Settings,
    factory: SessionFactory,
    machine_id: int,
    req: IdentifyRequest,
    actor: str,
    offer: Offer,
) -> dict[str, Any] | Accepted:
    """:func:`identify` now, or the identify job that runs it when the client asked for a
    job (``Prefer: respond-async``) or its cost is over JOB_SYNC_MAX_COST. The input is
    checked first either way: a refusal is a synchronous 4xx, never a failed job."""
    given = identification_input(session, settings, machine_id, req)
    if offer.prefer_async or given.cost() > settings.job_sync_max_cost:
        spec = {
            "task": "identify",
            "machine_id": machine_id,
            "req": req.model_dump(),
            "actor": actor,
        }
        return offer.submit(spec, "identify")
    return identify(session, settings, factory, machine_id, req, actor)
