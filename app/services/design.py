"""Design studies of stored machines: isolator selection and tolerance (cached per
revision and request; a job when the client asks or the cost is over JOB_SYNC_MAX_COST)."""

from __future__ import annotations

from typing import Literal

from sqlalchemy.orm import Session

from app.config import Settings
from app.schemas.design import IsolatorDesignRequest, ToleranceRequest

from .analysis import stored_analysis
from .offer import Accepted, Offer

Kind = Literal["tolerance", "isolator-design"]


def study(
    session: Session,
    settings: Settings,
    machine_id: int,
    kind: Kind,
    req: ToleranceRequest | IsolatorDesignRequest,
    offer: Offer | None = None,
) -> str | Accepted:
    """The study of the machine's revision as JSON text, from the cache when repeated; a
    job on a miss when ``offer`` takes it (the limits are checked before any work)."""
    params = req.model_dump(exclude={"revision"})
    return stored_analysis(session, settings, machine_id, req.revision, kind, params, offer)
