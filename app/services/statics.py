"""Static deflection under gravity and forces into the floor of stored machines, through
the cache (the floor forces as a job when long, like the other sweeps)."""

from __future__ import annotations

from sqlalchemy.orm import Session

from app.config import Settings
from app.schemas import UnbalanceRequest
from app.schemas.statics import StaticRequest

from . import operating, workers
from .analysis import compute_stored, lookup
from .offer import Accepted, Offer


def static(session: Session, settings: Settings, machine_id: int, req: StaticRequest) -> str:
    """The static deflection's JSON text of a stored machine (one dense solve: no job)."""
    params = {"gravity_m_s2": list(req.gravity_m_s2)}
    look = lookup(session, machine_id, req.revision, "static", params)
    if look.hit is not None:
        return look.hit
    text = compute_stored(
        session, settings, look, lambda m: workers.execute("static", m.to_dict(), params, settings)
    )
    assert isinstance(text, str)  # no offer: never a job
    return text


def transmitted(
    session: Session,
    settings: Settings,
    machine_id: int,
    req: UnbalanceRequest,
    offer: Offer | None = None,
) -> str | Accepted:
    """The forces into the floor over speed (the unbalance request's speeds), JSON text, or
    a job on a cache miss when ``offer`` takes it."""
    return operating.stored(session, settings, machine_id, "transmitted", req, offer)


def transmitted_chart(
    session: Session, settings: Settings, machine_id: int, req: UnbalanceRequest
) -> str:
    """The chart of the forces into the floor with the resonance zones, JSON text."""
    look = operating.lookup_chart(session, settings, machine_id, "transmitted", req)
    if look.hit is not None:
        return look.hit
    return operating.draw_chart(session, settings, look, "transmitted", req)
