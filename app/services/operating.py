"""Operating-condition analyses of stored or inline machines (cached for stored ones)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

from pydantic import BaseModel
from sqlalchemy.orm import Session

from app.config import Settings

from . import cache, limits, workers
from .analysis import cached
from .common import validated
from .machines import machine_with_definition, read_revision

if TYPE_CHECKING:  # jobs imports the services that import this module
    from .jobs import Accepted, Offer

Kind = Literal["harmonic", "frf", "unbalance", "resonance-zones", "campbell"]


def _params(req: BaseModel) -> dict[str, Any]:
    return req.model_dump(exclude={"revision", "machine"}, exclude_none=False)


def stored(
    session: Session,
    settings: Settings,
    machine_id: int,
    kind: Kind,
    req: BaseModel,
    offer: Offer | None = None,
) -> str | Accepted:
    """The analysis of a stored machine as JSON text, from the cache when repeated; a job
    on a miss when ``offer`` takes it."""
    params = _params(req)
    limits.check_operating(kind, params, settings)
    revision = getattr(req, "revision", None)
    if revision is None:
        _, rev = machine_with_definition(session, machine_id)
    else:
        rev = read_revision(session, machine_id, revision)
    definition = rev.definition
    if offer is not None:
        with session.begin():
            hit = cache.lookup(session, rev.content_hash, cache.request_hash(kind, params))
        if hit is not None:
            return hit
        job = offer.take(
            kind, validated(definition, settings).to_dict(), params, digest=rev.content_hash
        )
        if job is not None:
            return job
    return cached(
        session,
        settings,
        kind,
        rev.content_hash,
        params,
        lambda: workers.execute(kind, validated(definition, settings).to_dict(), params, settings),
    )


def stored_dict(
    session: Session, settings: Settings, machine_id: int, kind: Kind, req: BaseModel
) -> tuple[dict[str, Any], str]:
    """The analysis as a dict and the machine's name (for charts)."""
    import json

    text = stored(session, settings, machine_id, kind, req)
    assert isinstance(text, str)  # no offer: never a job
    _, rev = machine_with_definition(session, machine_id)
    result: dict[str, Any] = json.loads(text)
    return result, str(rev.definition["name"])


def inline(
    settings: Settings, kind: Kind, req: BaseModel, offer: Offer | None = None
) -> str | Accepted:
    params = _params(req)
    limits.check_operating(kind, params, settings)
    machine = validated(req.machine.core_dict(), settings, prefix="machine.")  # type: ignore[attr-defined]
    job = None if offer is None else offer.take(kind, machine.to_dict(), params)
    return job or workers.execute(kind, machine.to_dict(), params, settings)
