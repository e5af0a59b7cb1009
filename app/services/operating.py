"""Operating-condition analyses of stored or inline machines (cached for stored ones)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel
from sqlalchemy.orm import Session

from app.config import Settings

from . import limits, workers
from .analysis import cached
from .common import validated
from .machines import machine_with_definition, read_revision

Kind = Literal["harmonic", "frf", "unbalance", "resonance-zones", "campbell"]


def _params(req: BaseModel) -> dict[str, Any]:
    return req.model_dump(exclude={"revision", "machine"}, exclude_none=False)


def stored(
    session: Session, settings: Settings, machine_id: int, kind: Kind, req: BaseModel
) -> str:
    """The analysis of a stored machine as JSON text, from the cache when repeated."""
    params = _params(req)
    limits.check_operating(kind, params, settings)
    revision = getattr(req, "revision", None)
    if revision is None:
        _, rev = machine_with_definition(session, machine_id)
    else:
        rev = read_revision(session, machine_id, revision)
    definition = rev.definition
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
    _, rev = machine_with_definition(session, machine_id)
    result: dict[str, Any] = json.loads(text)
    return result, str(rev.definition["name"])


def inline(settings: Settings, kind: Kind, req: BaseModel) -> str:
    params = _params(req)
    limits.check_operating(kind, params, settings)
    machine = validated(req.machine.core_dict(), settings, prefix="machine.")  # type: ignore[attr-defined]
    return workers.execute(kind, machine.to_dict(), params, settings)
