"""Analyses of stored and inline machines, through the cache for stored ones."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from sqlalchemy.orm import Session

from app.config import Settings
from app.db.session import reading
from app.dynamics import Machine
from app.errors import NotFound
from app.schemas import InlineModalRequest, InlineResponseRequest, ModalRequest, ResponseRequest
from app.store import cache
from app.store.cache import content_hash
from app.store.machines import get_revision, machine_of, revision_by_id, validated

from . import workers
from .offer import Accepted, Offer


def modal_text(
    definition: dict[str, Any], method: str, modes: int | None, settings: Settings
) -> str:
    """The modal JSON of a validated definition, computed in a worker within the limits."""
    return workers.execute("modal", definition, {"method": method, "modes": modes}, settings)


def exact_modal(session: Session, settings: Settings, machine: Machine) -> dict[str, Any]:
    """All exact modes of ``machine`` (the modal JSON), through the cache."""
    text = cached(
        session,
        settings,
        "modal",
        content_hash(machine.to_dict()),
        {"method": "exact", "modes": None},
        lambda: modal_text(machine.to_dict(), "exact", None, settings),
    )
    result: dict[str, Any] = json.loads(text)
    return result


def response_text(
    definition: dict[str, Any],
    initial: dict[str, float],
    initial_velocity: dict[str, float],
    t_end: float,
    samples: int,
    settings: Settings,
) -> str:
    """The free-response JSON of a validated definition, computed in a worker."""
    params = {
        "initial": initial,
        "initial_velocity": initial_velocity,
        "t_end": t_end,
        "samples": samples,
    }
    return workers.execute("response", definition, params, settings)


def cached(
    session: Session,
    settings: Settings,
    kind: str,
    definition_hash: str,
    params: dict[str, Any],
    compute: Callable[[], str],
) -> str:
    """The cached JSON text for (kind, definition, params), computing it on a miss."""
    req_hash = cache.request_hash(kind, params)
    with session.begin():
        hit = cache.lookup(session, definition_hash, req_hash)
    if hit is not None:
        return hit
    text = compute()
    cache.store(session, definition_hash, req_hash, kind, text, settings)
    return text


@dataclass(frozen=True)
class Lookup:
    """A stored revision's cache look-up: its hit, or what computing the miss needs."""

    revision_id: int
    digest: str
    kind: str
    params: dict[str, Any]
    request_hash: str
    hit: str | None
    machine_id: int


def lookup(
    session: Session, machine_id: int, revision: int | None, kind: str, params: dict[str, Any]
) -> Lookup:
    """One query for the revision's content hash and its cached result (cheap enough for
    the event loop; NotFound for an unknown machine or revision)."""
    req_hash = cache.request_hash(kind, params)
    with reading(session) as db:
        found = cache.revision_lookup(db, machine_id, revision, req_hash)
    if found is None:
        with session.begin():
            get_revision(session, machine_id, revision)  # raises the precise NotFound
        raise NotFound(f"machine {machine_id} not found", "id")  # pragma: no cover
    rev_id, digest, hit = found
    return Lookup(rev_id, digest, kind, params, req_hash, hit, machine_id)


def compute_stored(
    session: Session,
    settings: Settings,
    look: Lookup,
    compute: Callable[[Machine], str],
    offer: Offer | None = None,
) -> str | Accepted:
    """On a miss: load and validate the definition, then a job when ``offer`` takes it, or
    compute and store in the cache."""
    machine = revision_machine(session, settings, look.revision_id)
    if offer is not None:
        job = offer.take(look.kind, machine.to_dict(), look.params, digest=look.digest)
        if job is not None:
            return job
    text = compute(machine)
    cache.store(session, look.digest, look.request_hash, look.kind, text, settings)
    return text


def stored_analysis(
    session: Session,
    settings: Settings,
    machine_id: int,
    revision: int | None,
    kind: str,
    params: dict[str, Any],
    offer: Offer | None = None,
) -> str | Accepted:
    """Analysis ``kind`` of a stored revision as JSON text: from the cache when repeated,
    else a job when ``offer`` takes it, else computed in a worker and cached."""
    look = lookup(session, machine_id, revision, kind, params)
    if look.hit is not None:
        return look.hit
    return compute_stored(
        session,
        settings,
        look,
        lambda m: workers.execute(kind, m.to_dict(), params, settings),
        offer,
    )


def revision_machine(session: Session, settings: Settings, revision_id: int) -> Machine:
    """The validated machine of the revision row ``revision_id`` (a look-up's)."""
    with session.begin():
        rev = revision_by_id(session, revision_id)
    return machine_of(session, rev, settings)


def lookup_modal(session: Session, machine_id: int, req: ModalRequest) -> Lookup:
    return lookup(
        session, machine_id, req.revision, "modal", {"method": req.method, "modes": req.modes}
    )


def compute_modal(
    session: Session,
    settings: Settings,
    look: Lookup,
    req: ModalRequest,
    offer: Offer | None = None,
) -> str | Accepted:
    return compute_stored(
        session,
        settings,
        look,
        lambda m: modal_text(m.to_dict(), req.method, req.modes, settings),
        offer,
    )


def lookup_response(session: Session, machine_id: int, req: ResponseRequest) -> Lookup:
    params = req.model_dump(include={"initial", "initial_velocity", "t_end", "samples"})
    return lookup(session, machine_id, req.revision, "response", params)


def compute_response(
    session: Session,
    settings: Settings,
    look: Lookup,
    req: ResponseRequest,
    offer: Offer | None = None,
) -> str | Accepted:
    return compute_stored(
        session,
        settings,
        look,
        lambda m: response_text(m.to_dict(), settings=settings, **look.params),
        offer,
    )


def machine_modal(session: Session, settings: Settings, machine_id: int, req: ModalRequest) -> str:
    """The modal JSON of a stored machine, from the cache or computed and cached."""
    look = lookup_modal(session, machine_id, req)
    if look.hit is not None:
        return look.hit
    text = compute_modal(session, settings, look, req)
    assert isinstance(text, str)  # no offer: never a job
    return text


def machine_response(
    session: Session, settings: Settings, machine_id: int, req: ResponseRequest
) -> str:
    """The response JSON of a stored machine, from the cache or computed and cached."""
    look = lookup_response(session, machine_id, req)
    if look.hit is not None:
        return look.hit
    text = compute_response(session, settings, look, req)
    assert isinstance(text, str)  # no offer: never a job
    return text


def inline_modal(
    settings: Settings, req: InlineModalRequest, offer: Offer | None = None
) -> str | Accepted:
    machine = validated(req.machine.core_dict(), settings, prefix="machine.").to_dict()
    params = {"method": req.method, "modes": req.modes}
    job = None if offer is None else offer.take("modal", machine, params)
    return job or modal_text(machine, req.method, req.modes, settings)


def inline_response(
    settings: Settings, req: InlineResponseRequest, offer: Offer | None = None
) -> str | Accepted:
    machine = validated(req.machine.core_dict(), settings, prefix="machine.").to_dict()
    params = req.model_dump(include={"initial", "initial_velocity", "t_end", "samples"})
    job = None if offer is None else offer.take("response", machine, params)
    return job or response_text(machine, settings=settings, **params)
