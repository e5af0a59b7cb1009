"""Operating-condition analyses of stored or inline machines (cached for stored ones)."""

from __future__ import annotations

import json
from typing import Any, Literal

from pydantic import BaseModel
from sqlalchemy.orm import Session

from app import figures
from app.config import Settings
from app.dynamics.campbell import CampbellResult
from app.dynamics.frf import FrfResult
from app.dynamics.transmitted import TransmittedResult
from app.dynamics.unbalance import UnbalanceResult
from app.dynamics.zones import ZonesResult
from app.schemas import CampbellRequest, FrfRequest, UnbalanceRequest, ZonesRequest
from app.store.machines import definition_of, get_revision, validated
from app.store.measurements import last_measurement

from . import limits, workers
from .analysis import Lookup, cached, lookup, stored_analysis
from .charts import chart_cache_key, store_chart
from .offer import Accepted, Offer

Kind = Literal["harmonic", "frf", "unbalance", "resonance-zones", "campbell", "transmitted"]


def _params(req: BaseModel) -> dict[str, Any]:
    return req.model_dump(exclude={"revision", "machine"}, exclude_none=False)


def _with_context(params: dict[str, Any], in_service: bool) -> dict[str, Any]:
    """The params with the advice's context filled in where the request left it to us
    (only the analyses that word advice have one)."""
    if "context" in params and params["context"] is None:
        return {**params, "context": "service" if in_service else "design"}
    return params


def in_service(session: Session, machine_id: int) -> bool:
    """Whether the machine has measured data (running records, measured modes or an
    identification): its advice is then for a machine in service, else for a design."""
    with session.begin():
        return last_measurement(session, machine_id) is not None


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
    params = _with_context(_params(req), in_service(session, machine_id))
    limits.check_operating(kind, params, settings)
    revision = getattr(req, "revision", None)
    return stored_analysis(session, settings, machine_id, revision, kind, params, offer)


def _analysis(
    session: Session,
    settings: Settings,
    kind: Kind,
    digest: str,
    definition: dict[str, Any],
    params: dict[str, Any],
) -> str:
    """The JSON text of one analysis of a stored definition (content hash ``digest``),
    from the cache or computed in a worker and cached."""
    return cached(
        session,
        settings,
        kind,
        digest,
        params,
        lambda: workers.execute(kind, validated(definition, settings).to_dict(), params, settings),
    )


ChartKind = Literal["frf", "unbalance", "campbell", "transmitted"]


def lookup_chart(
    session: Session, settings: Settings, machine_id: int, kind: ChartKind, req: BaseModel
) -> Lookup:
    """The cache look-up of the chart of analysis ``kind`` (one indexed query: cheap enough
    for the event loop), after the request's limits are checked."""
    params = _with_context(_params(req), in_service(session, machine_id))
    limits.check_operating(kind, params, settings)
    cache_kind, key = chart_cache_key(kind, params)
    return lookup(session, machine_id, getattr(req, "revision", None), cache_kind, key)


def draw_chart(
    session: Session, settings: Settings, look: Lookup, kind: ChartKind, req: BaseModel
) -> str:
    """On a chart miss: the analyses it draws (through the cache), the Plotly figure's JSON
    text, kept in the cache with them (a worker thread's work: figures take 10–100 ms)."""
    params = _with_context(_params(req), in_service(session, look.machine_id))
    with session.begin():
        definition = definition_of(session, look.revision_id)
    name = str(definition["name"])

    def result(of: Kind, of_params: dict[str, Any]) -> dict[str, Any]:
        doc: dict[str, Any] = json.loads(
            _analysis(session, settings, of, look.digest, definition, of_params)
        )
        return doc

    def zones() -> ZonesResult:
        zones_params = _params(ZonesRequest())
        limits.check_operating("resonance-zones", zones_params, settings)
        return ZonesResult.from_dict(result("resonance-zones", zones_params))

    data = result(kind, params)
    if kind == "frf":
        figure = figures.bode_figure(FrfResult.from_dict(data), name)
    elif kind == "unbalance":
        figure = figures.unbalance_figure(UnbalanceResult.from_dict(data), zones(), name)
    elif kind == "transmitted":
        figure = figures.transmitted_figure(TransmittedResult.from_dict(data), zones(), name)
    else:
        figure = figures.campbell_figure(CampbellResult.from_dict(data), name)
    text = figures.figure_json(figure)
    store_chart(session, settings, look.digest, kind, params, text)
    return text


#: The request model of each chart kind that may become a job (a job's spec holds the
#: request as plain data; the worker reads it back through this).
CHART_REQUESTS: dict[str, type[BaseModel]] = {
    "frf": FrfRequest,
    "unbalance": UnbalanceRequest,
    "campbell": CampbellRequest,
}


def chart_job(
    session: Session, settings: Settings, look: Lookup, kind: ChartKind, req: BaseModel,
    offer: Offer,
) -> Accepted | None:  # fmt: skip
    """On a chart miss: the chart as a job when the client asked for one or its analysis
    costs over JOB_SYNC_MAX_COST, so that no synchronous chart runs long; None: draw it
    now. The limits were checked by :func:`lookup_chart` (a refusal stays a 4xx)."""
    with session.begin():
        definition = definition_of(session, look.revision_id)
    params = _with_context(_params(req), in_service(session, look.machine_id))
    c = limits.cost(kind, limits.Size.of(definition), params)
    if not offer.prefer_async and c.value <= settings.job_sync_max_cost:
        return None
    spec = {
        "task": "chart",
        "machine_id": look.machine_id,
        "kind": kind,
        "req": req.model_dump(mode="json"),
    }
    return offer.submit(spec, f"{kind} chart")


def chart_text(
    session: Session, settings: Settings, machine_id: int, kind: ChartKind, req: BaseModel
) -> str:
    """The chart's Plotly JSON text, from the cache or drawn (a chart job's work)."""
    look = lookup_chart(session, settings, machine_id, kind, req)
    return look.hit if look.hit is not None else draw_chart(session, settings, look, kind, req)


def stored_dict(
    session: Session, settings: Settings, machine_id: int, kind: Kind, req: BaseModel
) -> tuple[dict[str, Any], str]:
    """The analysis as a dict and the machine's name (the printable report)."""
    text = stored(session, settings, machine_id, kind, req)
    assert isinstance(text, str)  # no offer: never a job
    with session.begin():
        rev = get_revision(session, machine_id, None)
    result: dict[str, Any] = json.loads(text)
    return result, str(rev.definition["name"])


def inline(
    settings: Settings, kind: Kind, req: BaseModel, offer: Offer | None = None
) -> str | Accepted:
    params = _with_context(_params(req), False)
    limits.check_operating(kind, params, settings)
    machine = validated(req.machine.core_dict(), settings, prefix="machine.")  # type: ignore[attr-defined]
    job = None if offer is None else offer.take(kind, machine.to_dict(), params)
    return job or workers.execute(kind, machine.to_dict(), params, settings)
